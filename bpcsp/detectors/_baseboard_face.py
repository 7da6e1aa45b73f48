"""A boundary-only line with a baseboard's face below it is that baseboard's top (rooms7).

In a room the baseboard is often wood or trim coloured like the floor and has no lit cap
(the cap :mod:`._faint_foot` requires): its top -- wall paint above, the darker trim
below -- is the strongest floor-parallel line of the wall, and its foot -- trim above,
a floor of nearly the same colour below -- is a weak step the line search passes over.
Bound on the top, the wall stands ``rho h / (H - h)`` (10-50 cm) behind the true one, and
a plate found on it is a false outlet 0.3-0.8 m along the wall.

What the top has that a true foot does not is a *face* below it: a vertical painted
plane between the line and a parallel step where a baseboard's foot would be
(``rho (H - h) / H``, h 4-20 cm), smoother along the lines than the floor below that step
(the floor's grain, seams and mottling recede; a painted face shows none).  Below a true
foot, what lies between the line and any parallel step in front of it (a shadow's edge,
a plank seam, a rug) is floor on both sides: the same texture (ratio near 1).

:func:`face_below` measures this on the faint-foot test's primed lines
(:func:`._faint_foot.sample_foot_lines` with ``cut_rows``: cut where they
leave the image) with :func:`._faint_foot.faint_foot` without the cap, with its own thresholds (:class:`FaceParams`).  When the face is there, no wall
is bound (the hypotheses stay for the target's vote: a wall 10-50 cm wrong is worse
than none).  With ``FaceParams.rebind`` the foot at the face's bottom is verified as a
hypothesis with the line as its baseboard's top (the faint-foot test's verification)
and bound instead when it verifies; off, because the step below was as often a
shadow's or a rug's edge in front of the wall as the baseboard's foot.  Only for a boundary-only best seen within ``max_oblique_deg`` of square;
one remap of ~100 x 160 samples (the faint-foot test's), about 2-3 ms, only where the
faint-foot test did not bind a foot.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

import numpy as np

from ..errors import InputError, require_number

__all__ = ["FaceParams", "face_below"]


@dataclass(frozen=True)
class FaceParams:
    """Thresholds of the baseboard-face test (gray levels, fractions, degrees).

    Attributes
    ----------
    enabled : bool
        Run the test (True).
    max_oblique_deg : float
        Only planes seen within this of square (70, as the faint-foot test).
    min_step : float
        The step at the face's bottom, gray levels (3; the true walls' feet of the wall
        sets show 0.6-1.6 of noise there, a floor step in front of a dark wall up to 12).
    max_face_texture : float
        The face's texture contrast (variation along the lines over the mean level)
        over the floor's below the step (0.8: a painted face is smoother than a floor,
        a floor in shadow as textured for its light; :func:`face_contrast`).
    min_agree : float
        Fraction of the run's pieces with the step's sign (0.6: furniture in front cuts
        the run into pieces).
    min_prominence : float
        The step less its shading ramp, as a fraction of the step (0.5).
    rebind : bool
        Bind the foot at the face's bottom when it verifies (False: no wall).  On 13
        held-out and tuning room sets the verified foot was the true one in 4 images
        and a shadow's or a rug's edge 17-50 cm in front in 5 (two of them true walls
        before), so the face only says the line is not the foot.
    """

    enabled: bool = True
    max_oblique_deg: float = 70.0
    min_step: float = 3.0
    max_face_texture: float = 0.8
    min_agree: float = 0.6
    min_prominence: float = 0.5
    rebind: bool = False

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name in ("enabled", "rebind"):
                if not isinstance(v, bool):
                    raise InputError(f"expected true or false, got {v!r:.40}", field=f.name)
                continue
            require_number(v, f.name)
        for name in ("min_agree", "max_face_texture", "min_prominence"):
            if getattr(self, name) > 1:
                raise InputError(f"expected a fraction <= 1, got {getattr(self, name)!r:.40}",
                                 field=name)


def _faint_params(fp, q: FaceParams):
    """The faint-foot test's parameters with this test's thresholds and no cap.  Its raw
    texture gate stays at 1.0 (the face no rougher than the floor in gray levels) before
    the light-normalised contrast of :func:`face_contrast` (``max_face_texture``) is
    checked: a bright face over a darker floor must pass both."""
    return replace(fp, min_cap=0.0, min_step=q.min_step, min_z=1e-6, min_agree=q.min_agree,
                   min_prominence=q.min_prominence, max_face_texture=1.0)


def face_contrast(px: np.ndarray, inten: np.ndarray, k: int, fp) -> float:
    """The face's texture contrast over the floor's: the along-line variation of the
    rows between the candidate's own edge and the step at row ``k`` (the face), each
    over its mean intensity, against the same of as many pixels' rows below the step
    (the floor; the rows of :func:`._faint_foot.faint_foot`).  A texture's variation
    scales with its light: a floor in a shadow's band is as textured for its light as
    the floor in front, a painted face is not.  NaN when either has too few rows."""
    face = (px >= fp.min_px) & (px <= px[k] - fp.step_px)
    floor = (px >= px[k] + fp.step_px) & \
        (px <= px[k] + fp.step_px + max(px[k] - fp.min_px, 4.0))
    if face.sum() < 2 or floor.sum() < 2:
        return float("nan")
    rough = np.abs(np.diff(inten, axis=1)).mean(1)
    level = np.maximum(inten.mean(1), 1.0)
    c = rough / level
    return float(c[face].mean() / max(c[floor].mean(), 1e-9))


def face_below(view, band, thr, best, p):
    """(foot, why) for boundary-only candidate ``best``: (None, None) when no baseboard
    face is seen below it (or the test does not apply); (foot, None) with the verified
    foot at the face's bottom (a candidate dict, as :func:`._faint_foot.faint_foot_candidate`
    returns) to bind instead (only with ``rebind``); (None, why) when the face is seen
    (and, with ``rebind``, its foot does not verify): no wall.
    ``best["baseboard_face"]`` keeps the measurement.  Not made on a chroma channel's
    band (``band.chroma``: its steps are not gray levels)."""
    from . import _faint_foot as _faint
    from . import _wall_order as _ord
    from ._wall_boundary import _run_holds, _sense_bottoms
    from ._wall_verdicts import _as_foot

    q = p.face
    if not q.enabled or best.get("top") is not None or getattr(band, "chroma", False) or \
            _ord.oblique_deg(view, best) > q.max_oblique_deg:
        return None, None
    fp = _faint_params(p.faint, q)
    smp = _faint.sample_foot_lines(view, band, best, p, fp, cut_rows=True)
    if smp is None:
        return None, None
    m = _faint.faint_foot(*smp, fp, p.min_baseboard_height, p.max_baseboard_height)
    best["baseboard_face"] = m
    if not np.isfinite(m["h"]):
        return None, None
    m["face_contrast"] = face_contrast(smp[1], smp[2], int(m["k"]), fp)
    if not m["face_contrast"] <= q.max_face_texture:
        return None, None
    H = float(view.C[2])
    rho_f = best["rho"] * (H - m["h"]) / H
    why = (f"no floor–wall boundary candidate is clearly a wall (the best, boundary only, "
           f"has a baseboard's face below it: a step of {abs(m['step']):.1f} gray levels "
           f"{m['h'] * 100:.0f} cm down, the face {m['face_contrast']:.2f} of the floor's "
           f"texture contrast: a baseboard's top")
    if not q.rebind:
        return None, why + ")"
    thr_f = max(0.5 * p.min_gradient, 0.15 * abs(m["step"]))
    o = _sense_bottoms(view, band, thr_f, [(best["phi"], rho_f, 0.0)], p)[0]
    if o is None or not _run_holds(o, p) or o["n_sup"] < 0.5 * best["bottom"]["n_sup"]:
        return None, why + ", its foot not supported along the run)"
    foot = dict(phi=best["phi"], rho=float(rho_f), bottom=o, foot=False)
    if not _as_foot(view, band, thr, foot, p):
        return None, why + ", its foot not verified)"
    foot["thr"] = thr_f
    foot["confidence"] = best["confidence"]
    foot["reason"] = "boundary + baseboard"
    foot["terms"]["face_step"] = float(m["step"])
    foot["terms"]["face_h"] = float(m["h"])
    foot["terms"]["face_contrast"] = float(m["face_contrast"])
    return foot, None
