"""Which wall hypotheses are walls, and in which order (step 4 of
:mod:`bpcsp.detectors.wall`): the score of a candidate, its continuity and corner ends,
the verdicts a box's edge or a floor seam fails (occlusion of the floor behind it, a
floor family going on behind it, crossing lines, a foot below it), the baseboard tops
that are not feet, and the order of the hypotheses that pass."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from . import _edge_foot as _edge
from . import _farther_foot as _far
from . import _wall_crossing as _cross
from . import _wall_doubt as _doubt
from . import _wall_evidence as _ev
from . import _floor_only as _fo
from . import _wall_order as _ord
from . import _wall_surface as _surf
from ._wall_params import WallParams
from ._wall_view import _image_of, _image_offsets, _line_points, _line_samples, _wall_pose, _wrap
from ._wall_boundary import _ridge_points, _run_holds, _sense_bottoms
from ._wall_top import _sense_top

#: Lines turned up to this much from a wall (and within its baseboard band at both ends
#: of its seen run) are its own baseboard lines: a short or low-resolution run's fitted
#: direction is uncertain by a few degrees (1.7-3.8° measured at 320x240), more than
#: the 1.5° that decides on its own
_SAME_WALL_MAX_TURN_DEG = 10.0


def _same_wall(a, b, view, p: "WallParams") -> bool:
    """Whether hypothesis b is the same wall as a: its floor line no farther behind a's
    than a baseboard top seen as a floor line (or within 3 cm in front) -- parallel
    within 1.5°, or turned up to ``_SAME_WALL_MAX_TURN_DEG`` and inside that band at
    both ends of a's seen run."""
    turn = abs(np.angle(np.exp(1j * (a["phi"] - b["phi"]))))
    if turn > np.radians(_SAME_WALL_MAX_TURN_DEG):
        return False
    H = view.C[2]
    behind = a["rho"] * p.max_baseboard_height / max(H - p.max_baseboard_height, 1e-3)
    if turn <= np.radians(1.5):
        return -0.03 <= b["rho"] - a["rho"] <= behind + 0.03 or \
            abs(b["rho"] - a["rho"]) <= 0.03
    run = a.get("bottom")
    if run is None:
        return False
    ends = _line_points(view, a["phi"], a["rho"], np.array([run["s0"], run["s1"]]))[:, :2]
    nb = np.array([np.cos(b["phi"]), np.sin(b["phi"])])
    d = b["rho"] - (np.asarray(view.c2[:2], float) - ends) @ nb   # b beyond a's ends (m)
    return bool(np.all((d >= -0.03) & (d <= behind + 0.03)))


def _corner_ends(view, band, thr, c, p: "WallParams") -> int:
    """How many ends of the candidate's seen extent (0, 1, 2) stand at a vertical edge
    on its plane (a corner, the wall's end, a door casing): the vertical line at that
    end from 5 cm to 60 cm above the floor is primed and the gradient across it
    (±2 px) sensed at 7 positions 2 px apart around the end; an end counts when 3/4
    of the line is supported at one of them."""
    b = c["bottom"]
    hs = np.linspace(0.05, 0.6, 24)
    ends = np.array([b["s0"], b["s1"]])
    # the run may stop a few pixels short of the corner: probe 7 positions 2 px apart
    # around each end
    e2 = _line_points(view, c["phi"], c["rho"], np.stack([ends, ends + 0.01]), 0.0)
    uv_e = view.project(e2)
    px_per_m = np.hypot(*(uv_e[1] - uv_e[0]).T) / 0.01
    ds = 2.0 / np.maximum(np.nan_to_num(px_per_m, nan=1e3), 1.0)
    s_probe = (ends[:, None] + np.arange(-3, 4)[None, :] * ds[:, None]).ravel()      # (14,)
    pts = _line_points(view, c["phi"], c["rho"], s_probe[:, None], hs[None, :])   # (14, 24, 3)
    up = pts.copy()
    up[..., 2] += 1e-3
    uv2 = view.project(np.stack([pts, up]))
    uv, d = uv2[0], uv2[1] - uv2[0]
    d = d / np.maximum(np.hypot(d[..., 0], d[..., 1]), 1e-12)[..., None]
    nrm = np.stack([-d[..., 1], d[..., 0]], -1)
    cam = view.camera
    ok = np.isfinite(uv).all(-1) & np.isfinite(nrm).all(-1)
    uv, nrm = np.where(ok[..., None], uv, -10.0), np.where(ok[..., None], nrm, 0.0)
    ok &= (uv[..., 0] >= 2) & (uv[..., 0] <= cam.width - 3) & (uv[..., 1] >= band.y0 + 2) \
        & (uv[..., 1] <= band.y1 - 3)
    offs = np.arange(-2.0, 2.5, 1.0)
    q = uv[..., None, :] + offs[:, None] * nrm[..., None, :]
    a, m = band.aligned(q, np.broadcast_to(nrm[..., None, :], q.shape))
    cos_al = np.cos(np.radians(p.alignment_deg))
    sup = ((np.abs(a) >= thr) & (np.abs(a) >= cos_al * m)).any(-1) & ok
    n_ok = ok.sum(1)
    hit = ((n_ok >= 6) & (sup.sum(1) >= 0.75 * np.maximum(n_ok, 1))).reshape(2, -1)
    return int(hit.any(1).sum())


def _continuity(view, band, thr, c, p: "WallParams") -> None:
    """The candidate's ``continuity`` (its run over 0.6 of its visible length, at most
    1; 1 when the run ends at a corner) and ``corners`` (:func:`_corner_ends`), in c."""
    b = c["bottom"]
    cont = min(1.0, b["run_px"] / max(0.6 * b["visible_px"], 1e-9))
    # a run that stops short of the line's visible length may end at a corner
    c["corners"] = _corner_ends(view, band, thr, c, p) if cont < 1.0 else 0
    c["continuity"] = 1.0 if c["corners"] else cont


def _foot_hidden(view, c, p: "WallParams") -> bool:
    """Whether the candidate, were it the top edge of the tallest baseboard, would have
    its foot (the wall's floor line, ``rho (H - h) / H``) below the image over most of
    its extent: then the foot's absence says nothing (the line may be a baseboard's
    top as well as a wall's foot)."""
    H = view.C[2]
    if H <= p.min_baseboard_height:
        return False
    b = c["bottom"]
    rho_w = c["rho"] * (H - min(p.max_baseboard_height, 0.5 * H)) / H
    uv = view.project(_line_points(view, c["phi"], rho_w, np.linspace(b["s0"], b["s1"], 16),
                                   0.0))
    cam = view.camera
    with np.errstate(invalid="ignore"):
        inside = np.isfinite(uv).all(1) & (uv[:, 0] >= 0) & (uv[:, 0] <= cam.width - 1) \
            & (uv[:, 1] >= 0) & (uv[:, 1] <= cam.height - 3)
    return bool(inside.mean() < 0.5)


def _score(c, p: "WallParams"):
    """Evidence terms, quality and ranking key of one sensed candidate (in place)."""
    b, t = c["bottom"], c["top"]
    top_frac = t["frac"] if t is not None else 0.0
    cont = c["continuity"]
    tr = c["texture_ratio"]
    tex = 1.0                         # uninformative: the floor as plain as the wall
    if c["textured_floor"] and np.isfinite(tr):
        # 1 up to half the floor's texture above the line, 0.25 from max_texture_ratio
        tex = float(np.clip(1.0 - 0.75 * (tr - 0.5) / max(p.max_texture_ratio - 0.5, 1e-6),
                            0.25, 1.0))
    c["quality"] = float(b["frac"] * cont * tex * (0.75 + 0.25 * top_frac))
    c["evidence"] = float(b["n_sup"] * cont * (1.0 + 2.0 * top_frac) * max(tex, 1e-3))
    c["terms"] = dict(bottom_fraction=b["frac"], continuity=cont, texture_ratio=tr,
                      top_fraction=top_frac, corners=c["corners"], supported_px=b["n_sup"],
                      run_m=abs(b["s1"] - b["s0"]), step_ratio=b["step_ratio"],
                      baseboard_height=t["h"] if t is not None else float("nan"))
    c["score"] = 0.5 * (b["frac"] + top_frac)


def _two_edges(view, band, thr, a, b, p: "WallParams") -> bool:
    """Whether candidates a and b (parallel within 1.5°, within 3 cm on the floor) are
    two edges, not one sensed twice (``WallParams.keep_apart_duplicates``): of one
    polarity (a band of intermediate intensity between them: a face between the floor
    and a lit cap), where their images lie more than ``2 search_px`` apart (at least
    a sixth of a's extent), farther apart at the near end than 1.5 times at the far one
    (as parallel floor lines are in perspective), and each
    is supported on its own line by a ±1 px search at ``min_bottom_fraction`` of the
    samples there.  A line fitted to one edge but tilted against it (supported within
    ``search_px`` where it crosses the edge, 10 px off it at the other end) is not."""
    if not p.keep_apart_duplicates or a["bottom"]["sign"] != b["bottom"]["sign"]:
        # (opposite polarities bound a stripe -- a lit cap, a seam --: one feature)
        return False
    ab = a["bottom"]
    ss = np.linspace(*sorted((ab["s0"], ab["s1"])), 48)
    ua, na = _image_of(view, a["phi"], a["rho"], ss, 0.0)
    # (the lines are parallel within 1.5°: the same s is the point beside)
    ub = view.project(_line_points(view, b["phi"], b["rho"], ss, 0.0))
    sep = np.abs(np.sum((ub - ua) * na, 1))
    apart = np.isfinite(sep) & (sep > 2 * p.search_px)
    if apart.sum() < 8:
        return False
    # parallel floor lines lie farther apart in the image toward the camera: two lines
    # closer together at their near end than at their far one are not parallel (one
    # edge, sensed by two tilted lines)
    pts = _line_points(view, a["phi"], a["rho"], ss[[0, -1]], 0.0)
    near = int(np.argmin(np.hypot(pts[:, 0] - view.c2[0], pts[:, 1] - view.c2[1])))
    s_near, s_far = (sep[0], sep[-1]) if near == 0 else (sep[-1], sep[0])
    if not (np.isfinite(s_near) and np.isfinite(s_far)) or s_near < 1.5 * s_far:
        return False
    cos_al = float(np.cos(np.radians(p.alignment_deg)))
    offs = np.array([-1.0, -0.5, 0.0, 0.5, 1.0])
    for c in (a, b):
        uv, nrm = _image_of(view, c["phi"], c["rho"], ss[apart], 0.0)
        ok = np.isfinite(uv).all(1) & np.isfinite(nrm).all(1)
        if ok.sum() < 8:
            return False
        pts = uv[ok][:, None, :] + offs[None, :, None] * nrm[ok][:, None, :]
        g = band.sample(pts)
        v = c["bottom"]["sign"] * (g[..., 0] * nrm[ok][:, None, 0] + g[..., 1] * nrm[ok][:, None, 1])
        k = np.argmax(v, 1)
        r = np.arange(len(k))
        sup = (v[r, k] >= thr) & (v[r, k] >= cos_al * np.hypot(g[r, k, 0], g[r, k, 1]))
        if sup.mean() < p.min_bottom_fraction:
            return False
    return True


#: px between the samples along the parallel lines the family test primes (the
#: detector's own line search uses 3: the family test needs support, not extent)
_FAMILY_STEP_PX = 6.0


def _family_verdict(view, band, thr, c, p: "WallParams"):
    """None, or why the candidate is a floor line: the floor's seams parallel to it go
    on behind it (:func:`bpcsp.detectors._wall_order.family_behind`) -- at the spacing
    they have in front of it (at any angle of view), or as two or more long seams
    behind a plane seen within ``max_oblique_deg`` of square.  The measurements go to
    ``c["family"]``."""
    op = p.order
    H = float(view.C[2])
    fam = _ord.family_behind(
        c["phi"], c["rho"], H, min(p.max_baseboard_height, 0.5 * H),
        lambda cands: _sense_bottoms(view, band, thr, cands, p, step=_FAMILY_STEP_PX,
                                     step_ratio=False),
        p.min_run_px, p.min_run_m, p.max_range, op, p.min_distance,
        image_step=lambda rs: _image_offsets(view, c, rs))
    c["family"] = fam
    if fam["family_periodic"] and "family_grid_m" in fam:
        return (f"it is one of a regular family of parallel floor seams (three more "
                f"behind it, {100 * fam['family_grid_m']:.0f} cm apart)")
    if fam["family_periodic"]:
        return (f"it is one of a regular family of parallel floor seams "
                f"({100 * fam['family_front_m']:.0f} cm apart in front of it and behind)")
    if _ord.oblique_deg(view, c) <= op.max_oblique_deg and \
            fam["family_behind"] >= op.min_family:
        return (f"a repeating family of floor lines parallel to it continues behind it "
                f"({fam['family_behind']} lines, {100 * fam['family_spacing_m']:.0f} cm "
                f"apart)")
    return None


def _foot_below_verdict(view, band, thr, c, p: "WallParams"):
    """None, or why candidate c (no baseboard top verified above it) is the top edge of
    a baseboard: the floor lines where that baseboard's foot would be (``rho (H - h) /
    H`` for h from ``min_baseboard_height`` to ``max_baseboard_height``, every
    centimetre of floor, at least 2 ``search_px`` from c in the image) are sensed in
    one batch, and a step edge supported there over ``order.min_foot_below`` of c's run
    (run tests as any candidate's) is the foot.  Off on planes seen more than
    ``order.max_oblique_deg`` off square.  ``c["below"]``: the fraction found."""
    op = p.order
    c["below"] = 0.0
    H = float(view.C[2])
    if not op.min_foot_below > 0 or c["top"] is not None or H <= p.max_baseboard_height or \
            _ord.oblique_deg(view, c) > op.max_oblique_deg:
        return None
    rs = _edge.foot_rhos(c["rho"], H, (p.min_baseboard_height, p.max_baseboard_height),
                         lambda r: _image_offsets(view, c, r), 2 * p.search_px,
                         floor_step_m=0.01)
    if rs.size == 0:
        return None
    b = c["bottom"]
    a0, a1 = sorted((b["s0"], b["s1"]))
    best, key = 0.0, (0.0, 0.0)
    for r, o in zip(rs, _sense_bottoms(view, band, thr, [(c["phi"], float(r), 0.0) for r in rs],
                                       p)):
        if not _run_holds(o, p):
            continue
        o0, o1 = sorted((o["s0"], o["s1"]))
        f = max(0.0, min(a1, o1) - max(a0, o0)) / max(a1 - a0, 1e-9)
        best = max(best, f)
        if f >= op.min_foot_below and r > key[0]:
            # the first step edge below the line: the nearest to it on the floor
            key = (float(r), 0.0)
            c["below_line"] = dict(phi=c["phi"], rho=float(r), bottom=o, foot=False)
    c["below"] = float(best)
    c["terms"]["foot_below"] = float(best)
    if best >= op.min_foot_below:
        return (f"a step edge parallel to it is seen below it where a baseboard's foot "
                f"would be ({100 * best:.0f} % of its run): the top edge of a baseboard")
    return None


def _as_foot(view, band, thr, c, p: "WallParams") -> bool:
    """Verify and score candidate c (a line found top-down, ``phi, rho, bottom``) as the
    main search does a bottom-up one: its baseboard top must be verified above it (a
    foot found below a boundary-only line has that line as its top).  In place; False
    when it is no wall hypothesis."""
    b = c["bottom"]
    t = _sense_top(view, band, thr, c["phi"], c["rho"], b["s0"], b["s1"], p)
    if t is None or not t["ok"]:
        return False
    c["top"] = t
    c["texture_ratio"], c["textured_floor"] = float("nan"), False
    _continuity(view, band, thr, c, p)
    _score(c, p)
    return True


def _crossing_verdict(view, fgrad, c, p: "WallParams"):
    """None, or why candidate c is floor: straight segments along the floor's crossing
    lines seen just behind it (:mod:`bpcsp.detectors._wall_crossing`).  The
    measurements go to ``c["crossing"]`` and ``c["terms"]``."""
    if not p.crossing_evidence:
        return None
    b = c["bottom"]
    m = _cross.crossing_behind(view, fgrad, c["phi"], c["rho"], b["s0"], b["s1"],
                               p.min_gradient, p.crossing)
    c["crossing"] = m
    c["terms"].update({k: float(m[k]) for k in _cross.TERMS})
    return _cross.verdict(m, p.crossing)


def _top_of(view, x, y, tol_m: float = 0.03) -> bool:
    """Whether candidate ``y`` lies where candidate ``x``'s verified baseboard top does
    (parallel within 1.5°, its floor line within ``tol_m`` + 2 % of ``rho H / (H -
    h)``): the rule :func:`_drop_baseboard_tops` applies."""
    t, H = x["top"], float(view.C[2])
    if t is None or not np.isfinite(t["h"]) or t["h"] >= H:
        return False
    r_top = x["rho"] * H / (H - t["h"])
    return abs(_wrap(y["phi"] - x["phi"])) < np.radians(1.5) and \
        abs(y["rho"] - r_top) <= tol_m + 0.02 * r_top


def _drop_baseboard_tops(view, scored, rejected, p: "WallParams", tol_m: float = 0.03,
                         check=None):
    """A candidate that lies where another one's verified baseboard top does (parallel
    within 1.5°, its floor line within ``tol_m`` of that top edge's, ``rho H / (H -
    h)``) is that wall's baseboard top seen as a floor line: it goes to ``rejected``.
    With ``check`` (:func:`_wall_verdict` of a candidate), a candidate that fails it
    drops only lines that fail it too: a grout line with the next one as its
    "baseboard top" must not turn down the true foot behind it (it is rejected itself
    when it ranks first)."""
    H = float(view.C[2])
    drop = set()
    for i, x in enumerate(scored):
        t = x["top"]
        if i in drop or t is None or not np.isfinite(t["h"]) or t["h"] >= H:
            continue
        tops = [j for j, y in enumerate(scored)
                if y is not x and j not in drop and _top_of(view, x, y, tol_m)]
        if tops and check is not None and check(x) is not None:
            # x is no wall itself: it turns down only the lines on it that are no wall
            # either (a grout line with the true foot as its "top" keeps the foot)
            tops = [j for j in tops if check(scored[j]) is not None]
        for j in tops:
            drop.add(j)
            rejected.append(_rejected(
                view, scored[j], f"it is the top edge of the baseboard of the wall "
                f"{x['rho']:.2f} m away ({100 * t['h']:.0f} cm up)", p))
    if p.edge_on_tops:
        _drop_unverified_tops(view, scored, rejected, drop, p, check)
    return [c for j, c in enumerate(scored) if j not in drop]


def _drop_unverified_tops(view, scored, rejected, drop, p: "WallParams", check=None):
    """Seen edge-on (more than ``texture_max_oblique_deg`` off square, where the texture
    test abstains), two boundary-only candidates parallel within 1.5° with opposite
    polarities, the farther where the nearer's baseboard top would lie (``rho H /
    (H - h)`` for h in the baseboard range), are the foot and the top of one baseboard
    whose top the vote missed (blur): the farther goes to ``rejected`` (indices into
    ``drop``), when the nearer passes the wall verdict ``check``."""
    H = float(view.C[2])
    if H <= p.max_baseboard_height:
        return
    for i, x in enumerate(scored):
        if i in drop or x["top"] is not None or \
                _ord.oblique_deg(view, x) <= p.texture_max_oblique_deg:
            continue
        lo = x["rho"] * H / (H - p.min_baseboard_height)
        hi = x["rho"] * H / (H - p.max_baseboard_height)
        tops = [j for j, y in enumerate(scored)
                if y is not x and j not in drop and y["top"] is None
                and y["bottom"]["sign"] != x["bottom"]["sign"]
                and abs(_wrap(y["phi"] - x["phi"])) < np.radians(1.5)
                and lo <= y["rho"] <= hi]
        if tops and check is not None and check(x) is not None:
            continue
        for j in tops:
            drop.add(j)
            h = H * (1.0 - x["rho"] / scored[j]["rho"])
            rejected.append(_rejected(
                view, scored[j], f"seen edge-on, it is the (unverified) top edge of the "
                f"baseboard of the wall {x['rho']:.2f} m away ({100 * h:.0f} cm up)", p))


def _surface_verdict(view, chroma, c, band) -> "str | None":
    """The reason candidate c is not a wall when the surface where its plane would be
    seen has the floor's colour (:func:`._wall_surface.surface_above`: floor on both
    sides), else None; the measurements go to ``c["terms"]``."""
    c["surface"] = sf = _surf.surface_above(view, chroma, c, _line_points,
                                            _band_floor_chroma(view, chroma, band))
    c.setdefault("terms", {}).update({k: sf[k] for k in _surf.TERMS})
    if sf["floor_like"]:
        return (f"the surface where its wall would stand has the floor's colour (rg "
                f"distance {sf['above_to_front']:.3f} to the floor in front of it, the "
                f"floor {sf['floor_sat']:.3f} from gray): floor on both sides")
    return None


def _floor_chroma(view, chroma, band):
    """rg chromaticity of the floor nearest the camera: the band's bottom tenth of the
    frame (None for a gray frame)."""
    if not chroma.ok:
        return None
    cam = view.camera
    y0 = max(band.y0, int(0.88 * cam.height))
    ys, xs = np.mgrid[y0:cam.height - 1:4, 2:cam.width - 2:8]
    uv = np.stack([xs.ravel(), ys.ravel()], -1).astype(float)
    _, ok = view.floor_points(uv, view.C[2] * 20 + 10.0)
    return chroma.median(uv[ok])


def _band_floor_chroma(view, chroma, band):
    """:func:`_floor_chroma` of this band, measured once (the surface and the order
    tests both read it)."""
    if not hasattr(band, "floor_rg"):
        band.floor_rg = _floor_chroma(view, chroma, band)
    return band.floor_rg


def _floor_gradient(gray, band, p: "WallParams") -> "_ev.FloorGradient":
    """The frame's floor gradient for the wall evidence, its rows computed as they are
    read (the wall band's own blur and Sobel reused inside the band)."""
    return _ev.FloorGradient(gray, p.blur_sigma, sensor=band.sensor, band=band)


def _occlusion(view, fgrad, c, p: "WallParams") -> dict:
    """:func:`._wall_evidence.assess` of candidate c over its seen run and the line's
    visible stretch, kept in ``c["occlusion"]``."""
    b = c["bottom"]
    vis_s, _ = _line_samples(view, c["phi"], c["rho"], 0.0, p.max_range, 3.0)
    visible = (float(vis_s.min()), float(vis_s.max())) if vis_s.size else (b["s0"], b["s1"])
    c["occlusion"] = _ev.assess(view, fgrad, fgrad, c["phi"], c["rho"], b["s0"], b["s1"],
                                visible, c["corners"], p.gap_px, p.max_range, p.evidence)
    return c["occlusion"]


def _wall_verdict(view, band, thr, fgrad, c, p: "WallParams", chroma, floor_ref):
    """None when candidate c passes the occlusion evidence, the floor-seam family test
    and (``order_colour``) the colour of the surface in front of it, else the reason it
    is not a wall.  Each measurement is made once per candidate and its values go to
    ``c["terms"]``."""
    ev = c["occlusion"] if "occlusion" in c else _occlusion(view, fgrad, c, p)
    if ev["verdict"] is not None:
        return ev["verdict"]
    c["terms"].update({k: ev[k] for k in _ev.TERMS})
    _doubt.discount(c, ev)          # (once: the main loop may have applied it)
    if "family" not in c:
        v = _family_verdict(view, band, thr, c, p)
        if v is not None:
            c["terms"].update({k: float(c["family"][k]) for k in _ord.TERMS})
            ev["verdict"] = v
            return v
    if "family" in c:          # measured here or in the main loop: in the record either way
        c["terms"].update({k: float(c["family"][k]) for k in _ord.TERMS})
    if "crossing" not in c:
        v = _crossing_verdict(view, fgrad, c, p)
        if v is not None:
            ev["verdict"] = v
            return v
    if "below" not in c:
        v = _foot_below_verdict(view, band, thr, c, p)
        if v is not None:
            ev["verdict"] = v
            return v
    if p.surface_evidence and "surface" not in c:
        v = _surface_verdict(view, chroma, c, band)
        if v is not None:
            ev["verdict"] = v
            return v
    if p.order_colour and "front" not in c:
        c["front"] = fr = _ord.surface_of_front(view, chroma, c, _line_points, floor_ref)
        c["terms"].update(front_to_floor=fr["front_to_floor"],
                          front_to_wall=fr["front_to_wall"])
        if fr["on_wall"]:
            ev["verdict"] = (f"the surface just in front of it has its wall's colour, not "
                             f"the floor's (rg distance {fr['front_to_wall']:.3f} to the "
                             f"wall above, {fr['front_to_floor']:.3f} to the floor): a "
                             f"line on a wall")
            return ev["verdict"]
    if p.floor_only_evidence and "floor_only" not in c:
        v = _floor_only_verdict(view, fgrad, c, p, chroma)
        if v is not None:
            ev["verdict"] = v
            return v
    return None


def _floor_only_verdict(view, fgrad, c, p: "WallParams", chroma):
    """:mod:`._floor_only`: the plane above candidate c in view, and not the floor's
    surface; its numbers go to the rejection's record when it fails (records of the
    candidates it keeps are unchanged)."""
    b = c["bottom"]
    c["floor_only"] = m = _fo.measure(view, fgrad, chroma, c["phi"], c["rho"], b["s0"],
                                      b["s1"], p.floor_only, _ord.oblique_deg(view, c),
                                      c.get("corners", 0), p.min_gradient)
    m["verdict"] = _fo.verdict(m, p.floor_only)
    return m["verdict"]


def _order_hypotheses(view, band, thr, fgrad, scored, rejected, p: "WallParams",
                      image=None, sensed=()):
    """Objects stand in front of walls: demote a ranked candidate that would hide a
    farther one seen beyond its own ends (``_wall_order.hidden_split``; or, with the
    colour tests, right behind it over floor-coloured ground); whichever candidate
    ranks first must pass :func:`_wall_verdict`.  Demoted and failing candidates go to
    ``rejected`` with the reason."""
    op = p.order
    chroma = _ord.Chroma(image if image is not None else band.gray)
    floor_ref = _band_floor_chroma(view, chroma, band)

    def check(c):
        return _wall_verdict(view, band, thr, fgrad, c, p, chroma, floor_ref)

    scored = _drop_baseboard_tops(view, list(scored), rejected, p, check=check)
    scored.sort(key=lambda c: -c["evidence"])   # check() may have discounted some

    for _ in range(2 * len(scored) + 1):
        if not scored:
            break
        first = scored[0]
        v = check(first)
        if v is not None:
            rejected.append(_rejected(view, first, v, p))
            scored.pop(0)
            foot = first.get("below_line") if first.get("below", 0.0) >= \
                op.min_foot_below else None
            if foot is not None and _as_foot(view, band, thr, foot, p):
                # the baseboard's foot found below it is a hypothesis of its own: with
                # its top edge (the line rejected) verified, it is scored and ranked
                scored.append(foot)
                scored.sort(key=lambda c: -c["evidence"])
            continue
        if len(scored) > 1 and first["evidence"] < scored[1]["evidence"]:
            # its soft occlusion verdict discounted it below the next: ranked again
            # (each candidate is discounted once, so this re-sorts at most len(scored) times)
            scored.sort(key=lambda c: -c["evidence"])
            continue
        witness = None
        for o in scored[1:] if _ord.oblique_deg(view, first) <= op.max_oblique_deg else ():
            if _same_wall(first, o, view, p) or _same_wall(o, first, view, p):
                continue
            if o.get("foot") and not p.foot.witness:
                continue       # a swept line is a wall hypothesis, not a floor witness
            beyond, inside = _ord.hidden_split(view, first, o)
            where = None
            if beyond >= op.min_covered:
                f, where = beyond, "beyond its own ends"
            elif inside >= op.min_covered and p.order_colour and \
                    _ord.floor_between(view, chroma, first, o, _line_points) is True:
                f, where = inside, "over floor-coloured ground behind it"
            if where is None:
                continue
            # the farther line need not be a wall: a floor edge seen where the nearer
            # "wall" would hide it shows that one to be bounded (it ranks next and
            # must pass check() to be returned)
            witness = (o, f, where)
            break
        if witness is None and _ord.oblique_deg(view, first) <= op.max_oblique_deg:
            # a farther floor line sensed above the candidate's own run (verified or
            # not): a wall there would hide it (_wall_order.seen_above)
            f, o = _ord.seen_above(view, first, sensed, float(view.C[2]),
                                   min(p.max_baseboard_height, 0.5 * float(view.C[2])),
                                   op.min_seen_above, op.max_seen_turn_deg)
            if o is not None:
                witness = (o, f, "above its own run")
        if witness is None:
            break
        o, f, where = witness
        first["terms"]["hidden_beyond"] = f
        rejected.append(_rejected(
            view, first, f"a farther floor line ({o['rho']:.2f} m) is seen where its wall "
            f"would hide it ({100 * f:.0f} % of that line's run, {where}): an "
            f"object or a shadow in front of the wall", p))
        scored.pop(0)
        scored.sort(key=lambda c: -c["evidence"])
    return scored


def _rejected(view, c, reason: str, p: "WallParams") -> dict:
    """The record of a candidate turned down by the occlusion evidence."""
    b = c["bottom"]
    pose, dist = _wall_pose(view, c["phi"], c["rho"], 0.0, *sorted((b["s0"], b["s1"])))
    ev = c.get("occlusion") or {}
    return {"distance_m": float(dist), "yaw_deg": float(np.degrees(pose.euler[0])),
            "supported_px": float(b["n_sup"]), "reason": reason,
            **{k: float(ev[k]) for k in _ev.TERMS if k in ev},
            **{k: float(c["crossing"][k]) for k in _cross.TERMS if "crossing" in c},
            **{k: float(c["surface"][k]) for k in _surf.TERMS if "surface" in c},
            **{k: float(c["floor_only"][k]) for k in _fo.TERMS
               if c.get("floor_only", {}).get("verdict") is not None}}


def _farther_verdict(view, band, thr, best, p: "WallParams", image):
    """Why ``best`` is not bound (a farther floor boundary seen above it over floor:
    :mod:`._farther_foot`), or None.  Tested on planes seen near square only."""
    fp = p.farther
    if _ord.oblique_deg(view, best) > fp.max_oblique_deg:
        return None
    b = best["bottom"]
    sm = 0.5 * (b["s0"] + b["s1"])

    def image_pos(phi, rs):
        uv = view.project(_line_points(view, phi, np.asarray(rs, float), sm, 0.0))
        _, nrm = _image_of(view, phi, best["rho"], np.array([sm]), 0.0)
        return uv @ nrm[0]

    lines = _far.farther_lines(best, float(view.C[2]), p.max_baseboard_height, image_pos, fp)
    if not lines:
        return None
    pf = replace(p, gap_px=fp.gap_px)
    sensed = _sense_bottoms(view, band, thr, lines, pf, step=3.0, step_ratio=False)
    chroma = _ord.Chroma(image if image is not None else band.gray)
    o, inside = _far.farther_witness(view, best, lines, sensed, chroma, _line_points,
                                     _ord.hidden_split, _ord.floor_between, fp)
    if o is None:
        return None
    d = _wall_pose(view, best["phi"], best["rho"], 0.0, *sorted((b["s0"], b["s1"])))[1]
    return (f"no floor–wall boundary candidate is clearly a wall (the best, at {d:.2f} m, "
            f"has a farther floor boundary {o['rho'] - best['rho']:.2f} m behind it seen "
            f"over floor where its wall would hide it ({100 * inside:.0f} % of its run): an "
            f"object or a shadow in front of the wall)")


def _edge_foot(view, band, thr, best, p: "WallParams"):
    """Seen edge-on, the foot below ``best`` when ``best`` is its baseboard's top
    (:mod:`._edge_foot`): the foot as a verified candidate (its top ``best``), False
    when a line is there but does not verify as a foot, None when there is none."""
    ep = p.edge
    if _ord.oblique_deg(view, best) <= ep.min_oblique_deg:
        return None

    def image_pos(rs):
        return _image_offsets(view, best, rs)

    lines = _edge.foot_lines(best, float(view.C[2]), image_pos, ep)
    if not lines:
        return None
    sensed = [o if _run_holds(o, p) else None
              for o in _sense_bottoms(view, band, thr, lines, p)]
    foot = _edge.foot_below(best, lines, sensed, ep)
    if foot is None:
        return None
    if not _as_foot(view, band, thr, foot, p):
        return False
    # the foot must hold the refinement's ridge points (its first round's search): a
    # faint one that does not would fail the refinement -- then keep the line bound
    fb = foot["bottom"]
    f0, f1 = sorted((fb["s0"], fb["s1"]))
    if len(_ridge_points(view, band, thr, foot["phi"], foot["rho"], 0.0, f0, f1, fb["sign"],
                         p, p.search_px, floor_most=True, floor_half=2 * p.search_px,
                         spacing=2.0, step=0.5)) < 10:
        return None
    foot["confidence"] = best["confidence"]
    foot["reason"] = "boundary + baseboard"
    foot["terms"]["edge_foot_below_m"] = float(best["rho"] - foot["rho"])
    return foot
