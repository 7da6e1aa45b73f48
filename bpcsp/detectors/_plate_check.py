"""Is the fitted rectangle the model's plate?  Its inner features, measured top-down
(issue 16, items 4-5; docs/plate_checks.md).

A rectangle of the right size at the right height is not yet an outlet: a data-jack or
blank plate, a decora switch, a box's face or the sliver of a chair leg seen edge on
have one too.  After the fit, the inner features the model declares
(``inner_features`` in its YAML: the receptacle faces, the screw) are measured where
the fit puts them -- not only *at* the fit: a fitted pose is a few millimetres off
(on 96 room images the fits of true covers lie 3-12 mm from where their sockets show,
and at the fitted pose 25 of 55 showed none), so the verifier
(:func:`bpcsp.features.verify_inner_features`) is run on a small grid of poses along
the wall and in height around it (``window_m``) and the best is taken.

* Seen at up to ``edge_on_deg`` from the face's normal the plate passes with at least
  ``min_seen`` of its measurable darker features (openings: the sockets, a toggle's
  slot; all features if it declares none darker) seen (a feature tolerates one weak side: a
  chair leg over a socket's arc; tape over one socket leaves the other).  A plate with
  none measurable (too small in pixels, cut by the image border) is undetermined and
  passes: the outline decides, as without the check.  A plate whose outline is not
  seen whole is checked like any other (``exempt_partial``): a chair leg over the
  plate leaves a socket's flats and one arc, and where it does not, the fit itself
  is usually off (on 96 room images the one true cover behind a leg the check
  rejected was fitted 60 degrees off in yaw); exempting partial outlines let three
  false outlets back in (their fits had 2-3 of 4 edges).
* Seen edge on, a receptacle face is a dark slit across the sliver 1-2 px wide
  (:func:`._line_partial.slit_scores`, in units of the gradient noise): where the
  sockets should be, the centre line of the sliver is darker than the face above and
  below them and than the wall either side.  Within ``slit_window_m`` along the wall
  of the fit the best contrast is taken; the plate passes when it reaches
  ``min_slit_sigma``.  A model whose darker features are all segments (a switch's
  toggle slot, whose lever hides it edge on) is not checked edge on.

  What that costs: a white cover at 85 degrees in a room often shows no slit at all
  (measured at the true pose: -2.8 to 4.8 sigma; green and protocol covers 12-80),
  and is lost.  ``min_slit_sigma = -15`` rejects only fits that are *bright* where
  the sockets should be dark (a lit edge: a leg's, a casing's, the end of a wall;
  4 of the 7 false outlets at 85 degrees on 96 room images) and keeps those covers:
  rooms 96 TP 57.3 % / FP 5.2 % and held-out rooms 48 TP 47.9 % / FP 8.3 %, against
  55.2 % / 1.0 % and 41.7 % / 6.2 % with 5 (docs/plate_checks.md).  The issue's
  acceptance counts false positives at every angle and true ones at 0 and 45
  degrees, hence 5.

  A slit that passes is then checked by the plate's ends (:mod:`._plate_ends`: a
  plate ends above and below, a cord does not) and by its openings' height along the
  plate (``pitch_edge_on``: a data jack's are 0.7 of a cover's; a turn about the
  vertical does not change it), measured at the fit and where the slit was found,
  with a stricter bar than face on (docs/plate_checks.md).

What fails is named in the detection's reason (``inner_features: 0 of 2 seen within
12 mm of the fit``).  A model without inner features is not checked.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..features import FrameGradient, InnerParams, to_gray, verify_inner_features
from ..geometry import Pose, PoseArray
from ._line_partial import PartialParams, slit_scores, slit_scores_each
from ._line_sensing import LineProjector, view_cosine
from ._plate_ends import PlateEndsParams, plate_ends_reasons
from ._socket_pitch import SocketPitchParams, pitch_confirms_visible, pitch_reasons

__all__ = ["PlateCheckParams", "check_plates", "inner_features_seen", "key_features",
           "sockets_along_wall"]


@dataclass(frozen=True)
class PlateCheckParams:
    """Parameters of :func:`check_plates`.

    Attributes
    ----------
    window_m, step_m : float
        The grid of poses around the fit on which the inner features are measured:
        offsets along the wall and in height within ±``window_m`` (12 mm), every
        ``step_m`` (3 mm): 81 poses, measured in one batch.
    min_seen : int
        Features seen at the best pose of the grid for a plate to pass (1).
    edge_on_deg : float
        Beyond this angle between the face's normal and the line of sight (75 degrees,
        the verifier's ``max_view_angle_deg``) the slits are measured instead.
    slit_window_m, slit_step_m : float
        Edge on, the slits are searched every ``slit_step_m`` (2 mm) within
        ±``slit_window_m`` (30 mm) along the wall: edge on, 2 cm along the wall is
        half a pixel.
    min_slit_sigma : float
        Edge on, a plate fails when the best slit contrast within the window is below
        this (5).  Measured at the fits of 96 room and 200 protocol images at 85
        degrees: protocol covers 5.8-80 (one taped cover fitted 11 cm off: 0.1), fits
        on legs, box edges and the far end of a wall -33 to 3.4, white room covers
        -11 to 4.8 (see the module docstring).
    small_plate_px : float
        A plate narrower than this in the image (16 px: 3 in at 45 degrees and 2.3 m)
        has sockets of 5-7 px whose sides blur into each other (lit from above, the
        lower flat's rim is as bright as the face): a socket counts as seen on its
        boundary support (the verifier's ``seen_support``) and its darkness, its sides
        not judged.  One protocol cover at 2.25 m and 45 degrees (0.46 support, both
        lower flats unsupported) needs it.
    small_contrast_sigma : float
        The darkness: the median gray on the face's centre line inside the socket at
        least this many noise sigmas below the face above, below and beside it
        (:func:`._line_partial.slit_scores`' contrast; 5).  Measured at 2.25 m: covers
        5.4-31, decora plates at most 2.5, blank ones at most 0.1 (a data jack's
        openings are dark too: 13-48).
    small_wide_offset, small_wide_ratio : float
        ... and as wide as the model's opening: the same contrast measured on the
        lines ``small_wide_offset`` (0.3) of the feature's width either side of its
        centre (a duplex face is 1.35 in wide: 10 mm) at least ``small_wide_ratio``
        (0.5) of the centre's, on both sides.  A data jack's keystone openings (0.58
        in, 15 mm wide: 7.5 mm either side of their centre) leave the face bright
        there.  At this size the verifier's own "seen" (sides a pixel or two apart)
        is not used: it called a socket seen where the face was brighter than the
        plate.  Measured at the true poses of 324 room images (seeds 3, 22, 23, 44,
        45), plates under 16 px, offset 0.4 and ratio 0.3: a socket seen on 36 of 50
        covers (44 on the darkness alone) and 7 of 36 data jacks (27).  At the fits
        (offsets 0.3/0.35/0.4, ratios 0.3/0.5 swept on rooms 96, held-out 48 + 48 and
        the protocol's taped covers at 2 m, tests/test_plate_checks.py) 0.3 and 0.5
        rejected the data jack fitted at 12 in on rooms 96 and lost no true cover;
        with 0.35 a taped protocol cover at 45 degrees was lost, with min(L, R)
        replaced by max the data jack passed.  None: the darkness alone (and the
        verifier's own sides), as before.
    small_hidden_sigma : float
        ... where one side's line is brighter than the face by more than this many
        noise sigmas (10), something lies in front of it (the protocol's tape over
        a socket's side: -12 to -35 sigma on a taped cover at 45 degrees and 2.25 m,
        whose other side was dark) and the other side alone decides; a data jack's
        face beside its openings measured -4 to 12.
    lateral : bool
        Edge on, the slit must also be darker than the wall either side of the sliver
        (:func:`._line_partial.slit_scores`' full score; True).  False (only darker
        than the face above, below and between the sockets) keeps a white cover on a
        dark wall, whose sockets are lighter than the wall (3 of 84 wall-variant
        images, ``wall-darkwall`` at 85 degrees, are lost with True), but on the
        protocol's 200 images at 85 degrees it rejected fits 2-25 cm along the wall
        from the cover that the protocol's radius counts as found: TP 92.0 -> 74.0 %.
    dark_wall_sigma : float or None
        ... except where the wall either side of the sliver is darker than the cover's
        face by more than this many noise sigmas (5): there a white cover's sockets
        are lighter than the wall, and only the face above, below and between them can
        show the slit (:func:`._line_partial.slit_scores`).  None: the lateral test
        everywhere.  Measured against None: 84 + 144 wall-variant images (seeds 5, 21)
        TP 81.7 -> 86.7 % and 83.3 -> 89.6 % (the ``wall-darkwall`` covers at 85
        degrees), 192 room images 3 true covers more and 2 false ones more (7 -> 9
        images); applied only on a bound wall it kept the false ones and lost the true.
    pitch : SocketPitchParams or None
        Where the openings pass (or cannot be measured), their extent along the
        plate's height (:mod:`._socket_pitch`): a data jack's openings are the model's
        sockets scaled by 0.7 about the centre, and fail.  None: not measured.
    pitch_confirm : bool
        A plate whose sockets the verifier does not see passes when both show, at
        the model's own extent, in the face's centre-line profile
        (:func:`._socket_pitch.pitch_confirms`: faint sockets of a green cover).
    ends : PlateEndsParams or None
        Edge on, where the slit passes: the image above and below the fit must not
        continue it (:mod:`._plate_ends`: a cord down the wall, a corner).  None: not
        measured.
    pitch_edge_on : SocketPitchParams or None
        Edge on, where the slit and the ends pass: the openings' extent along the
        plate's height as for ``pitch`` (a plate turns about the vertical, so
        foreshortening leaves it), with a stricter bar: the face's centre line lies
        within a pixel or two of the rim and bevel there, whose shading mixes into
        the profile.  Correlation at least 0.8 (``min_correlation``) and the face
        bright beyond the scaled openings by 0.7 of their contrast (``min_beyond``);
        ``max_view_deg`` 90.  Measured at the fits beyond 75 degrees on the held-out
        rooms seeds 23, 52, 137, 211 (main 5ed0dab): the three data jacks reported as
        outlets scaled 0.70, correlation 0.90-0.91, beyond 0.83-0.95; the 23 true
        covers at most 0.76 correlation where scaled below 0.825, and beyond at most
        0.49 where correlated above 0.7 (the normal bar, 0.7 / 0.5, would have
        passed that cover by 0.01).  None: not measured.
    exempt_partial : bool
        Pass a plate whose outline is partly unseen (``edges_seen`` below the model's
        edges) without measuring its inner features (False; see the module docstring).
    """

    window_m: float = 0.012
    step_m: float = 0.003
    min_seen: int = 1
    edge_on_deg: float = 75.0
    slit_window_m: float = 0.03
    slit_step_m: float = 0.002
    min_slit_sigma: float = 5.0
    exempt_partial: bool = False
    small_plate_px: float = 16.0
    lateral: bool = True
    dark_wall_sigma: float | None = 5.0
    small_contrast_sigma: float = 5.0
    small_wide_offset: float | None = 0.3
    small_wide_ratio: float = 0.5
    small_hidden_sigma: float = 10.0
    pitch: SocketPitchParams | None = SocketPitchParams()
    ends: PlateEndsParams | None = PlateEndsParams()
    pitch_confirm: bool = True
    pitch_edge_on: SocketPitchParams | None = SocketPitchParams(
        max_view_deg=90.0, min_correlation=0.8, min_beyond=0.7)


def _width_px(model, camera, camera_in_base, pose) -> float:
    """The plate's smaller projected extent (pixels) at ``pose``: the mean of its
    outline's horizontal edges' lengths, or inf if not in front of the camera."""
    uv = np.asarray(camera.project(model.points, camera_in_base.inverse().compose(pose)),
                    float)
    if not np.all(np.isfinite(uv)):
        return float("inf")
    e = np.linalg.norm(uv[model.edges[:, 1]] - uv[model.edges[:, 0]], axis=1)
    return float(e.min())


def key_features(model):
    """(darker, key): whether the model declares darker inner features (openings), and
    per feature whether it is a key one (a darker opening; every feature if none is)."""
    darker = any(f.polarity < 0 for f in model.inner_features)
    return darker, np.array([f.polarity < 0 or not darker for f in model.inner_features])


def _pose_on_wall(camera_in_base, pose):
    """(x0, yaw, along the wall, degrees from its normal) of a plate pose."""
    x0 = np.asarray(pose.xyz, float)
    yaw = float(pose.rpy[2])
    along = np.array([-np.sin(yaw), np.cos(yaw), 0.0])
    cosv = abs(view_cosine(camera_in_base, x0, yaw))
    return x0, yaw, along, float(np.degrees(np.arccos(min(1.0, cosv))))


def _plate_frame(model, camera, camera_in_base, pose, q, darker):
    """What both checks measure a pose with: (x0, yaw, along the wall, degrees from its
    normal, small, the grid of positions around it (M, 3)).  ``small`` (too few pixels
    wide for the verifier alone, see :func:`_best_inner`) only where it is not edge
    on (False there)."""
    x0, yaw, along, view = _pose_on_wall(camera_in_base, pose)
    small = darker and view <= q.edge_on_deg and \
        _width_px(model, camera, camera_in_base, pose) < q.small_plate_px
    g = np.arange(-q.window_m, q.window_m + 1e-9, q.step_m)
    ds, dz = (a.ravel() for a in np.meshgrid(g, g))
    grid = x0[None] + ds[:, None] * along[None] + dz[:, None] * np.array([0.0, 0, 1])
    return x0, yaw, along, view, small, grid


def _best_inner(gray, grad, model, camera, camera_in_base, xyz, yaw, key, small, q):
    """(required, seen, names of the required) of the model's key features at the
    best of the poses ``xyz`` (M, 3) with ``yaw``."""
    inn = verify_inner_features(grad, model, camera, camera_in_base,
                                PoseArray.from_euler(xyz, np.full(len(xyz), yaw)))
    # what tells the model's plate from another: its darker openings (the sockets,
    # the toggle's slot); a screw alone does not (a data jack's openings end 4 mm
    # from a cover's centre screw)
    req = inn.required & key[None]
    seen = inn.seen & key[None]
    if small:
        # small: a socket supported on its boundary and darker than the face above,
        # below and between (a decora rocker and a blank face are not)
        proj = LineProjector(camera, camera_in_base, yaw)
        feats = [f for f in model.inner_features if f.polarity < 0]
        offs = sorted({round(q.small_wide_offset * float(f.size[0]), 6) for f in feats}) \
            if q.small_wide_offset is not None else []
        along = np.array([-np.sin(yaw), np.cos(yaw), 0.0])
        # the centre lines and those either side of every opening, in one batch
        sets = [xyz] + [xyz + sgn * off * along[None] for off in offs for sgn in (-1.0, 1.0)]
        _, con_all, _ = slit_scores(gray, model, proj, np.concatenate(sets),
                                    PartialParams(), grad.sigma)
        con_all = con_all.reshape(len(sets), len(xyz), -1)
        con = con_all[0]
        ok = con / max(float(grad.sigma), 1e-6) >= q.small_contrast_sigma
        wide = np.ones_like(ok)
        if offs and feats:
            # as wide as the opening: dark on lines either side of its centre too (a
            # data jack's narrow keystone openings are not)
            sides = {off: [con_all[1 + 2 * i], con_all[2 + 2 * i]]
                     for i, off in enumerate(offs)}
            for j, f in enumerate(feats):
                off = round(q.small_wide_offset * float(f.size[0]), 6)
                dark_side = [c[:, j] >= q.small_wide_ratio * con[:, j] for c in sides[off]]
                # a side much brighter than the face there is something in front of
                # it (tape, a leg): it says nothing of the opening's width
                hidden = [c[:, j] <= -q.small_hidden_sigma * float(grad.sigma)
                          for c in sides[off]]
                wide[:, j] = (con[:, j] > 0) & (dark_side[0] | dark_side[1]) & \
                    (dark_side[0] | hidden[0]) & (dark_side[1] | hidden[1])
        dark = np.zeros_like(seen)
        cols = [i for i, f in enumerate(model.inner_features) if f.polarity < 0]
        dark[:, cols] = ok & wide
        by_dark = req & dark & (inn.support >= InnerParams().seen_support)
        # at this size the verifier's own sides are a pixel or two apart (it "saw" a
        # socket where the face is brighter than the plate): the darkness, its width
        # and the boundary support decide alone (without the width: as before)
        seen = by_dark if q.small_wide_offset is not None else seen | by_dark
    k = int(np.argmax(seen.sum(1) * 10.0 + np.nan_to_num(inn.score, nan=0.0)))
    names = ", ".join(n for n, r in zip(inn.names, req[k]) if r)
    return int(req[k].sum()), int(seen[k].sum()), names


def check_plates(gray, model, camera, camera_in_base, poses, params=None,
                 grad: FrameGradient | None = None, edges_seen=None) -> list:
    """Per pose (a list of Pose in base_link): None when the inner features the model
    declares show near it (or cannot be measured, or the model declares none, or --
    with ``exempt_partial`` -- ``edges_seen``, per pose, is fewer than the model's
    edges: its outline is partly hidden), else the reason it is not the model's plate
    (a str starting ``inner_features:``)."""
    q = params or PlateCheckParams()
    poses = list(poses)
    n_edges = len(model.edges)
    seen_all = [True] * len(poses) if edges_seen is None or not q.exempt_partial else \
        [int(e) >= n_edges for e in edges_seen]
    if not poses or not model.inner_features:
        return [None] * len(poses)
    gray = to_gray(gray)
    if grad is None:
        grad = FrameGradient.from_gray(gray)
    out = []
    darker, key = key_features(model)
    # edge on, only a darker opening with an area shows as a slit (a socket); a
    # switch's toggle slot is declared by its sides, and its lever, standing out of
    # the plate, hides it edge on (48 switch images: 0.4 sigma at a true switch)
    slits = any(f.polarity < 0 and f.kind != "segment" for f in model.inner_features)
    for pose, whole in zip(poses, seen_all):
        x0, yaw, along, view, small, grid = _plate_frame(model, camera, camera_in_base,
                                                         pose, q, darker)
        if view <= q.edge_on_deg:
            if not whole:                  # partly hidden: the outline decides
                out.append(None)
                continue
            # the fit itself first: where it shows the sockets the grid would too
            for xyz in (x0[None], grid):
                n_req, n_seen, names = _best_inner(gray, grad, model, camera,
                                                   camera_in_base, xyz, yaw, key, small, q)
                if n_req > 0 and n_seen >= min(q.min_seen, n_req):
                    break
            if n_req == 0 or n_seen >= min(q.min_seen, n_req):
                # the openings' extent along the plate's height: a data jack's are
                # the cover's scaled by 0.7 (:mod:`._socket_pitch`)
                out.append(pitch_reasons(gray, model, camera, camera_in_base, [pose],
                                         q.pitch)[0] if q.pitch is not None else None)
            elif q.pitch is not None and q.pitch_confirm and pitch_confirms_visible(
                    gray, model, camera, camera_in_base, pose, q.pitch):
                # faint sockets the per-feature sides miss: both, at the model's own
                # extent, in the face's centre-line profile -- or on the side of it an
                # occluder (a chair's slat over half the plate) leaves in view
                out.append(None)
            else:
                out.append(f"inner_features: {n_seen} of {n_req} seen ({names}) within "
                           f"{q.window_m * 1e3:.0f} mm of the fit")
            continue
        if not slits:
            out.append(None)
            continue
        s = np.arange(-q.slit_window_m, q.slit_window_m + 1e-9, q.slit_step_m)
        xyz = x0[None] + s[:, None] * along[None]
        proj = LineProjector(camera, camera_in_base, yaw)
        pp = PartialParams()
        if q.lateral:
            # with and without the bands, the frame sampled once
            sc = np.max([r[0] for r in slit_scores_each(
                gray, model, proj, xyz, pp, grad.sigma, bands=(True, False),
                dark_wall_sigma=q.dark_wall_sigma)], 0)
        else:
            # darker than the face above, below and between, whatever the wall beside
            # is (a dark wall is darker than a white cover's sockets)
            _, con, _ = slit_scores(gray, model, proj, xyz, pp, grad.sigma)
            sc = np.max(con, 1) / max(float(grad.sigma), 1e-6)
        at = int(np.argmax(sc))                 # where along the wall the slit is
        best = float(sc[at])
        if best >= q.min_slit_sigma:
            # a cord down the wall is a dark slit too: the plate must end
            why = plate_ends_reasons(gray, model, camera, camera_in_base, [pose],
                                     q.ends)[0] if q.ends is not None else None
            if why is None and q.pitch_edge_on is not None:
                # a data jack's openings are dark slits too: their extent along the
                # plate's height is the cover's scaled by 0.7, measured at the fit and
                # where the slit is (the fit 2-4 cm along the wall from a jack's
                # openings samples the wall beside them) -- once where they coincide
                at_pose = [pose] if np.allclose(xyz[at], pose.xyz) else \
                    [pose, Pose(xyz[at], pose.quat_xyzw)]
                why = next((r for r in pitch_reasons(
                    gray, model, camera, camera_in_base, at_pose, q.pitch_edge_on)
                    if r), None)
            out.append(why)
        else:
            out.append(f"inner_features: edge on ({view:.0f} deg), no dark socket slit "
                       f"within {q.slit_window_m * 1e3:.0f} mm of the fit (best "
                       f"{best:.1f} sigma < {q.min_slit_sigma:g})")
    return out


def inner_features_seen(gray, model, camera, camera_in_base, poses, params=None,
                        grad: FrameGradient | None = None) -> list:
    """Per pose: (required, seen) -- how many of the model's key inner features (its
    darker openings: an outlet's two sockets) are measurable there, and how many of
    them are seen -- at the best pose of :func:`check_plates`' grid around it, or None
    where they are not measured that way (seen edge on, a model without inner
    features).  The caller decides how many must be seen (``min(required, N)``).

    What a plate's outline alone cannot say, its inner features can: a fit whose
    edges continue past its corners is a longer structure's (a leg, a box) -- or a
    plate whose outline a chair's slat or rail in front of it continues (occlusion
    like tape: issue 16, item 5)."""
    q = params or PlateCheckParams()
    poses = list(poses)
    if not poses or not model.inner_features:
        return [None] * len(poses)
    gray = to_gray(gray)
    if grad is None:
        grad = FrameGradient.from_gray(gray)
    darker, key = key_features(model)
    out = []
    for pose in poses:
        _, yaw, _, view, small, grid = _plate_frame(model, camera, camera_in_base, pose,
                                                    q, darker)
        if view > q.edge_on_deg:
            out.append(None)
            continue
        n_req, n_seen, _ = _best_inner(gray, grad, model, camera, camera_in_base, grid,
                                       yaw, key, small, q)
        out.append((n_req, n_seen))
    return out


def sockets_along_wall(gray, model, camera, camera_in_base, pose, reach_m: float,
                       params=None, grad: FrameGradient | None = None):
    """Where along its wall a fit's sockets show: the best pose within ``reach_m``
    along the wall either way (every ``step_m``; in height within ``window_m``) by
    key inner features seen, then the verifier's score, then the nearest.

    A fit whose edges continue past its corners has a longer structure's edge in its
    outline: a leg's, a box's or a cast shadow's that lies across the plate (in front
    of it, or on the wall beside it).  That edge explains the outline edge it stands
    in for and pulls the fit up to half a plate width along the wall (rooms: 3.8 cm, a
    white cover at a chair's shadow boundary); the plate's own sockets place it.
    Returns (xyz (3,), required, seen) of that pose, or None seen edge on (beyond
    ``edge_on_deg``), for a model without darker inner features, or where nothing is
    measurable."""
    q = params or PlateCheckParams()
    if not model.inner_features:
        return None
    darker, key = key_features(model)
    if not darker:
        return None
    gray = to_gray(gray)
    if grad is None:
        grad = FrameGradient.from_gray(gray)
    x0, yaw, along, view = _pose_on_wall(camera_in_base, pose)
    if view > q.edge_on_deg:
        return None
    s = np.arange(-reach_m, reach_m + 1e-9, q.step_m)
    dz = np.arange(-q.window_m, q.window_m + 1e-9, q.step_m)
    ss, zz = (a.ravel() for a in np.meshgrid(s, dz))
    xyz = x0[None] + ss[:, None] * along[None] + zz[:, None] * np.array([0.0, 0, 1])
    inn = verify_inner_features(grad, model, camera, camera_in_base,
                                PoseArray.from_euler(xyz, np.full(len(xyz), yaw)))
    req = inn.required & key[None]
    seen = (inn.seen & key[None]).sum(1)
    n_req = req.sum(1)
    if not n_req.max(initial=0):
        return None
    # most seen, then the best score, then the nearest (lexicographic)
    k = int(np.lexsort((np.hypot(ss, zz), -np.nan_to_num(inn.score, nan=0.0), -seen))[0])
    return xyz[k], int(n_req[k]), int(seen[k])
