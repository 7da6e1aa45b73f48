"""Tracker: each frame primed by what earlier frames found (DESIGN.md §9).

Per frame (``Tracker.update``), with the camera pose in the fixed frame (whose z = 0
plane is the floor, so it stands in for base_link in every floor-based constraint):

1. **Walls.**  A mapped wall whose known floor line is in view is verified top-down
   (an intensity step across its predicted baseboard line, ~0.1 ms) and bound -- no
   wall detection.  Without one, a mapped object predicted in view binds the wall it
   lies on (its floor line may be out of the image).  Otherwise the wall detector
   runs; its wall is a (yaw, rho) measurement of a wall track (gated, fused) and the
   frame's bound wall (the track's estimate once confirmed, the frame's own before).
2. **Mapped objects** (confirmed tracks predicted in view), all entities in one
   batch, are verified and refined top-down (:mod:`._topdown`): the frame's gradient
   is measured across their predicted silhouettes against the frame's noise (one
   gradient of all their windows, one remap), Gauss-Newton on the point-to-line
   residuals with the map as the prior, the covariance from the same residuals.
   Verified with both edges across the wall: measured; with only two opposite edges
   (a taped cover, a white cover seen obliquely): verified, its position along the
   wall the map's (not measured), and now and then that position alone measured from
   the Canny edges across the wall in its window (:mod:`._along`).  What that does
   not verify, and tentative tracks, are refined from their prediction on their
   wall's line (s and z free, yaw the wall's) against the Canny edges of the window
   their predicted outlines cover -- no matching waves, no pose space; one batch per
   wall.  Where that is not supported either, ``local_samples`` back-projections on
   an interval of the line around the estimate (``k_sigma`` times the track's and
   tf's sigma along the wall) are sensed bottom-up in their window.
3. **New objects** are searched on the bound wall's line, minus what the predicted
   tracks cover, when the camera has moved or turned enough since the last search of
   that wall (or ``search_every`` frames passed); without any wall, on the target's
   unbound pose space (the single-frame search).
4. **Fusion.**  Each detection is a measurement of (x, y, z, yaw) in the fixed frame
   with the covariance of :mod:`bpcsp.engine._covariance` (image edges), the wall's (across the
   wall and in yaw) and the camera pose's (``tf_sigma_m``, ``tf_sigma_rad``);
   association by entity and Mahalanobis gate, robust fusion, confirmation in
   :mod:`._fusion`.  A track predicted in view and not found loses confidence.  In the
   map an object is held on its wall (:meth:`SceneMap.object_estimate`).

The tracker owns no I/O: frames in, :class:`FrameResult` out, ``tracker.map`` the
:class:`~bpcsp.stream.SceneMap`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..constraints import Ontology, build_pose_space
from ..engine import (SenseParams, front_face_points, outline_coverages, prime,
                      project_params, refine_on_edges_batch, sense)
from ..detectors import detect_wall
from ..errors import InputError
from ..features import extract_oriented_edges, to_gray
from ..geometry import Camera, Pose, PoseArray
from ..io import detection_record
from ..engine import covariance_6x6, edge_covariance
from ._along import refine_along
from ._fusion import FusionParams, Measurement, Track, wrap
from ._map import SceneMap, wall_pose
from ._topdown import TopDownItem, TopDownParams, refine_top_down

__all__ = ["Tracker", "TrackerParams", "FrameResult"]


def _wall_basis(wall: Pose) -> np.ndarray:
    """(4, 3): (s, z, yaw) on a wall in (x, y, z, yaw) (as bpcsp.engine._covariance)."""
    d = wall.rotation.as_matrix()[:, 1]
    return np.array([[d[0], 0.0, 0.0], [d[1], 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])

_ONTOLOGIES: dict = {}


def _ontology(onto):
    if onto is not None:
        return onto
    if "residential" not in _ONTOLOGIES:
        _ONTOLOGIES["residential"] = Ontology.load("residential")
    return _ONTOLOGIES["residential"]


@dataclass(frozen=True)
class TrackerParams:
    """What the tracker assumes and how much it searches (all configurable).

    Attributes
    ----------
    tf_sigma_m, tf_sigma_rad : float
        One-sigma uncertainty of the camera pose in the fixed frame (tf): position and
        orientation.  An object at range r moves by about r * tf_sigma_rad.
    k_sigma : float
        Half-width of a mapped object's interval along its wall, in sigmas.
    min_window_m, max_window_m : float
        Bounds of that half-width.
    local_samples : int
        Back-projections per mapped object (spread over the interval).
    search_every, search_move_m, search_turn_rad
        New objects are searched on the bound wall's line when this many frames have
        passed since the last search of that wall and target, or the camera has moved
        or turned this much since (1: every frame).
    cover_m : float
        Line samples this close to a predicted track are left out of the new-object
        search (the track's own window covers them).
    min_wall_px : float
        A mapped wall is "in view" when this much of its known floor line is seen.
    wall_sigma_floor : (yaw rad, distance m)
        Lower bounds on the wall detector's own sigmas (its fit reports the noise of a
        clean edge, not the baseboard-depth convention or the edge chosen).
    facing_max_rad : float
        An object is predicted visible up to this angle between its normal and the
        direction to the camera.
    unbound_search : bool
        Without a wall, search targets on their unbound pose spaces (costly).
    fuse_height : bool
        False (default): an object's height is the ontology's nominal one, as the
        detections report it (variance: half its tolerance squared); True: the height
        the refinement measures is fused.  On the rendered covers that measurement
        is 3.5-6 mm low (the bevelled cover's outline against the model's rectangle),
        more than the 5 mm budget allows, so it is off until the refinement's height
        is unbiased.
    top_down, top_down_margin_px, top_down_min_coverage, top_down_max_rms_px
        Mapped objects are refined from their prediction against the edges of a
        window this much larger than their predicted outline, and kept when the
        refined outline is covered by image edges to this fraction of its projected
        length (and ``top_down_min_length_px``) with this RMS, an edge across the
        wall among them; otherwise their local samples are sensed bottom-up.
        ``top_down_rounds`` association rounds, the first within
        ``top_down_max_dist_px`` of the prediction (halved each round).
    wall_probe_px, wall_min_step, wall_min_support
        A mapped wall in view is verified top-down: along its predicted floor line
        the gray levels this many pixels either side must differ by ``wall_min_step``
        at ``wall_min_support`` of the points, else the wall detector runs.
    fast_top_down, fast
        Mapped (confirmed) objects are first verified and refined by the frame's
        gradient across their predicted silhouettes, all of a frame's objects in one
        batch (:func:`._topdown.refine_top_down`, parameters ``fast``); what that does
        not verify goes the way above.
    fast_prior_k, fast_prior_min_m
        The prediction is that refinement's prior along the wall: this many of the
        map's (and tf's) sigmas, at least this.
    partial_bottom_up_every, partial_young_frames, partial_young_every
        An object verified by two opposite edges only (its position along the wall
        not measured) is also tried the way above every this many frames, and every
        ``partial_young_every`` frames while fewer than ``partial_young_frames``
        frames have measured it fully.
    fast_bevel : bool
        The top-down refinement sees the plate as the camera does: its outline at the
        wall where its ``outline_band`` puts it and, seen obliquely, the far edge of
        its bevelled front face (:func:`bpcsp.engine.front_face_points`; as
        :func:`bpcsp.engine.visible_outline`).  False: the model's outline and its copy
        ``thickness`` out, not inset -- a bevel too far out on the far side, which put
        the position along the wall 2-6 mm off at 40-60 degrees.
    partial_along : bool
        That try measures what the top-down verification left unmeasured, the position
        along the wall (and the height with it): two Gauss-Newton steps in (s, z) on
        the Canny edges of the window of the top-down outline plus
        ``top_down_margin_px`` (:mod:`._along`), ``s`` held by the edges across the
        wall; False: the object is refined from its prediction as a not verified one
        (``_track_top_down``'s Levenberg-Marquardt, about twice the cost).
    """

    tf_sigma_m: float = 0.003
    tf_sigma_rad: float = np.radians(0.05)
    k_sigma: float = 3.0
    min_window_m: float = 0.01
    max_window_m: float = 0.15
    local_samples: int = 3
    search_every: int = 10
    search_move_m: float = 0.3
    search_turn_rad: float = np.radians(10.0)
    cover_m: float = 0.12
    min_wall_px: float = 80.0
    wall_sigma_floor: tuple = (np.radians(0.05), 0.002)
    facing_max_rad: float = np.radians(88.0)
    unbound_search: bool = True
    top_down: bool = True
    fuse_height: bool = False
    wall_probe_px: float = 3.0
    wall_min_step: float = 8.0
    wall_min_support: float = 0.5
    top_down_margin_px: float = 12.0
    top_down_min_coverage: float = 0.4
    top_down_min_length_px: float = 20.0
    top_down_rounds: int = 2
    top_down_max_dist_px: float = 4.0
    top_down_max_rms_px: float = 2.0
    far: float = 5.0
    fast_top_down: bool = True
    fast_prior_k: float = 2.0
    partial_bottom_up_every: int = 3
    partial_young_frames: int = 12
    partial_young_every: int = 1
    fast_prior_min_m: float = 0.003
    partial_along: bool = True
    fast_bevel: bool = True
    fast: TopDownParams = TopDownParams()


@dataclass(eq=False)
class FrameResult:
    """What one frame gave.

    Attributes
    ----------
    detections : list of dict
        Detection records (DESIGN.md §6) in the fixed frame, each with ``track``,
        ``parent`` and ``covariance``; the wall bound in this frame first (with
        ``"source": "detector"`` or ``"map"``).
    timing_ms : dict
    predicted : list of dict
        ``{"track", "entity", "outline_px"}`` of the tracks predicted in view.
    fitted : list of dict
        ``{"track", "entity", "outline_px"}`` of the detections.
    wall : str or None
        Id of the wall bound in this frame.
    counts : dict
        Back-projections primed (``local``, ``new``), whether the wall detector ran.
    """

    stamp: float
    index: int
    name: str | None
    detections: list
    timing_ms: dict
    predicted: list = field(default_factory=list)
    fitted: list = field(default_factory=list)
    wall: str | None = None
    counts: dict = field(default_factory=dict)
    error: str | None = None

    def record(self) -> dict:
        """The frames.jsonl line."""
        out = {"stamp": self.stamp, "image": self.name if self.name is not None else self.index}
        if self.error is not None:
            out["error"] = self.error
            return out
        out["detections"] = self.detections
        out["timing_ms"] = {k: round(float(v), 3) for k, v in self.timing_ms.items()}
        out["counts"] = self.counts
        return out


@dataclass(eq=False)
class _Found:
    """One detection of a frame, from sense or from the top-down refinement."""

    entity: str
    pose_base: Pose
    pose_checked: Pose
    score: float
    corners_px: np.ndarray
    n_features: int
    imf: object
    source: str
    rms_px: float = float("nan")
    cov_info: dict | None = None       # the covariance's information (top-down)
    track: object = None               # the track it was verified as (top-down)
    meas: object = None                # its measurement, gated against that track
    theta: np.ndarray | None = None    # (x, y, z, yaw) when known (top-down)

    @classmethod
    def of(cls, d, imf, source):
        return cls(d.entity, d.pose_base, d.pose_checked if d.pose_checked is not None
                   else d.pose_base, float(d.score), np.asarray(d.corners_px, float),
                   d.n_features, imf, source, float(getattr(d, "refine_rms_px", np.nan)))

    def to_dict(self, frame: str, *, track=None, parent=None, covariance=None,
                extra=None) -> dict:
        return detection_record(self.entity, self.pose_base, score=self.score,
                                corners_px=self.corners_px, n_features=self.n_features,
                                frame=frame, parent=parent, covariance=covariance,
                                track=track, extra={"source": self.source, **(extra or {})})


@dataclass(eq=False)
class _FrameState:
    """What one update works on and collects."""

    image: np.ndarray
    camera: Camera
    cam: Pose
    stamp: float
    index: int
    wall_track: Track | None = None
    wall_pose: Pose | None = None
    wall_sig: tuple | None = None
    records: list = field(default_factory=list)
    predicted: list = field(default_factory=list)
    fitted: list = field(default_factory=list)
    counts: dict = field(default_factory=lambda: {"wall_detector": False, "local": 0,
                                                  "new": 0})
    times: dict = field(default_factory=dict)
    pred: dict = field(default_factory=dict)      # track id -> predicted outline
    fast: dict = field(default_factory=dict)      # track id -> _Found (top-down)
    walls: dict = field(default_factory=dict)     # wall track id -> its pose (cache)
    view_dir: float | None = None

    def add_time(self, key: str, t0: float) -> None:
        self.times[key] = self.times.get(key, 0.0) + (time.perf_counter() - t0) * 1e3


def _view_dir(camera_in_fixed: Pose) -> float:
    x, y, z, w = camera_in_fixed.quat_xyzw
    # the optical axis (the rotation's third column) in the fixed frame
    fx, fy = 2.0 * (x * z + w * y), 2.0 * (y * z - w * x)
    return float(np.arctan2(fy, fx))


def _upright(xyz, yaw: float) -> Pose:
    """An upright pose from (x, y, z) and yaw without a scipy round trip."""
    h = 0.5 * float(yaw)
    return Pose(np.asarray(xyz, float), np.array([0.0, 0.0, np.sin(h), np.cos(h)]))


class Tracker:
    """Detect walls and objects in a stream of frames and fuse them into a map.

    Parameters
    ----------
    targets : sequence of str
        ``"wall"`` and ontology entities with models.
    ontology : Ontology, optional
    fixed_frame : str
        Name of the frame the camera poses are given in (its z = 0 is the floor).
    params : TrackerParams, optional
    sense_params : SenseParams, optional
    wall_params : WallParams, optional
    fusion : FusionParams, optional
    """

    def __init__(self, targets=("wall", "outlet", "light_switch"), ontology=None,
                 fixed_frame: str = "odom", *, params: TrackerParams | None = None,
                 sense_params: SenseParams | None = None, wall_params=None,
                 fusion: FusionParams | None = None):
        self.ontology = _ontology(ontology)
        targets = list(targets)
        for t in targets:
            if t != "wall" and (t not in self.ontology or
                                self.ontology[t].model_name is None):
                raise InputError(f"unknown target {t!r}; known targets: wall, "
                                 f"{', '.join(self.ontology.targets())}", field="targets")
        self.targets = targets
        self.objects = [t for t in targets if t != "wall"]
        self.use_walls = "wall" in targets
        self.fixed_frame = fixed_frame
        self.params = params or TrackerParams()
        self.sense_params = sense_params or SenseParams()
        self.wall_params = wall_params
        self.map = SceneMap(fixed_frame, fusion)
        self.models = {t: self.ontology[t].model() for t in self.objects}
        self.index = 0
        self._searched: dict = {}
        self._bottom_up: dict = {}          # track id -> frame a partial was retried
        self._measured: dict = {}           # track id -> frames that measured it fully
        self._heights: dict = {}
        self._outline = {t: (self._across(m), self._pairs(m)) for t, m in self.models.items()}
        self._front = {t: front_face_points(m) if m.bevel > 0 and m.thickness > 0 and
                       self.params.fast_bevel else None for t, m in self.models.items()}
        self._back = {t: m.outline_points if self.params.fast_bevel else m.points
                      for t, m in self.models.items()}
        from ..detectors import WallParams
        self._baseboard_depth = (wall_params or WallParams()).baseboard_depth

    # -- prediction ---------------------------------------------------------------------
    def _wall_in_view(self, track: Track, camera: Camera, cam: Pose):
        """(length in pixels, pixels (K, 2)) of the wall's known floor line -- the front
        of its baseboard -- seen in the image."""
        none = (0.0, np.zeros((0, 2)))
        if track.extent is None:
            return none
        yaw, rho = float(track.x[0]), float(track.x[1]) + self._baseboard_depth
        n = np.array([np.cos(yaw), np.sin(yaw)])
        if n @ cam.xyz[:2] - rho <= 0:                  # seen from behind
            return none
        u = np.array([-n[1], n[0]])
        s = np.linspace(track.extent[0], track.extent[1], 80)
        pts = np.c_[rho * n[None] + s[:, None] * u[None], np.zeros(len(s))]
        far = np.hypot(*(pts[:, :2] - cam.xyz[:2]).T) <= self.params.far
        pc = (pts - cam.xyz) @ cam.rotation.as_matrix()
        front = pc[:, 2] > 0.3
        uv = camera.project_points(np.where(front[:, None], pc, [0.0, 0.0, 1.0]))
        ok = front & far & np.all(np.isfinite(uv), 1) & (uv[:, 0] >= 4) & \
            (uv[:, 0] <= camera.width - 5) & (uv[:, 1] >= 4) & (uv[:, 1] <= camera.height - 5)
        if ok.sum() < 2:
            return none
        seg = np.linalg.norm(np.diff(uv, axis=0), axis=1)
        return float(seg[ok[1:] & ok[:-1]].sum()), uv[ok]

    def _verify_wall(self, image, uv: np.ndarray) -> float:
        """Top-down check of a mapped wall: the fraction of points of its predicted
        floor line where the image steps in intensity across the line (the gray levels
        ``wall_probe_px`` either side differ by ``wall_min_step``)."""
        p = self.params
        if len(uv) < 3:
            return 0.0
        d = np.gradient(uv, axis=0)
        nrm = np.stack([-d[:, 1], d[:, 0]], 1) / np.maximum(
            np.linalg.norm(d, axis=1, keepdims=True), 1e-9)
        h, w = image.shape[:2]
        vals = []
        for sign in (-1.0, 1.0):
            q = uv + sign * p.wall_probe_px * nrm
            x = np.clip(np.round(q[:, 0]).astype(int), 0, w - 1)
            y = np.clip(np.round(q[:, 1]).astype(int), 0, h - 1)
            # the gray levels of the probed pixels only (no full-frame conversion)
            vals.append(to_gray(np.ascontiguousarray(image[y, x][None]))[0].astype(float))
        step = np.abs(vals[1] - vals[0])
        return float(np.mean(step >= p.wall_min_step))

    def _predict(self, track: Track, camera: Camera, cam: Pose):
        """The predicted outline (P, 2) of a track when it is in view (in range, facing
        the camera, the whole outline inside the image), else None."""
        xyz, yaw = self.map.object_xyz_yaw(track)
        to_cam = cam.xyz - xyz
        rng = float(np.hypot(to_cam[0], to_cam[1]))
        if rng > self.params.far or rng < 0.3:
            return None
        normal = np.array([np.cos(yaw), np.sin(yaw), 0.0])
        if float(normal @ to_cam) <= np.cos(self.params.facing_max_rad) * \
                max(float(np.linalg.norm(to_cam)), 1e-9):
            return None
        m = self.models[track.entity]
        c, s_ = np.cos(yaw), np.sin(yaw)
        pts = m.points @ np.array([[c, s_, 0.0], [-s_, c, 0.0], [0.0, 0.0, 1.0]]) + xyz
        r = cam.rotation.as_matrix()
        pc = (pts - cam.xyz) @ r
        if np.any(pc[:, 2] <= 0.3):
            return None
        uv = camera.project_points(pc)
        b = self.sense_params.border_px
        if not (np.all(np.isfinite(uv)) and uv[:, 0].min() >= b and uv[:, 1].min() >= b and
                uv[:, 0].max() <= camera.width - 1 - b and
                uv[:, 1].max() <= camera.height - 1 - b):
            return None
        return uv

    def _object_visible(self, track: Track, camera: Camera, cam: Pose) -> bool:
        return self._predict(track, camera, cam) is not None

    def _predicted(self, track: Track, fr: "_FrameState"):
        """:meth:`_predict`, once per track and frame."""
        if track.id not in fr.pred:
            fr.pred[track.id] = self._predict(track, fr.camera, fr.cam)
        return fr.pred[track.id]

    # -- the frame ----------------------------------------------------------------------
    def update(self, image, camera: Camera, camera_in_fixed: Pose, stamp: float,
               name: str | None = None) -> FrameResult:
        """Process one frame: predict, prime, sense, fuse (see the module notes)."""
        if not isinstance(camera, Camera):
            raise InputError(f"expected a Camera, got {type(camera).__name__}", field="camera")
        if not isinstance(camera_in_fixed, Pose):
            raise InputError(f"expected a Pose, got {type(camera_in_fixed).__name__}",
                             field="camera_in_fixed")
        t_start = time.perf_counter()
        times = {}
        index = self.index
        self.index += 1
        if not isinstance(image, np.ndarray) or image.ndim not in (2, 3):
            image = to_gray(image)                  # its error says what is wrong
        if image.shape[:2] != (camera.height, camera.width):
            raise InputError(f"image is {image.shape[1]}x{image.shape[0]} but the camera is "
                             f"{camera.width}x{camera.height}", field="image")
        # the edge extraction crops before it converts: a full gray image only for the
        # wall detector and the wall check
        fr = _FrameState(image, camera, camera_in_fixed, float(stamp), index)
        self._walls(fr)
        times["wall"] = fr.times.pop("wall")
        if self.params.top_down and self.params.fast_top_down:
            t0 = time.perf_counter()
            self._fast_top_down(fr)
            fr.add_time("track", t0)
        for entity in self.objects:
            self._entity(fr, entity)
        times.update(track=fr.times.get("track", 0.0), prime=fr.times.get("prime", 0.0),
                     sense=fr.times.get("sense", 0.0), fuse=fr.times.get("fuse", 0.0))
        times["total"] = (time.perf_counter() - t_start) * 1e3
        return FrameResult(stamp=stamp, index=index, name=name, detections=fr.records,
                           timing_ms=times, predicted=fr.predicted, fitted=fr.fitted,
                           wall=fr.wall_track.id if fr.wall_track is not None else None,
                           counts=fr.counts)

    def _walls(self, fr: "_FrameState") -> None:
        """Step 1: bind a verified mapped wall in view, else detect and fuse one."""
        p = self.params
        t0 = time.perf_counter()
        camera, cam, image = fr.camera, fr.cam, fr.image
        wall_track = None
        seen = [(self._wall_in_view(w, camera, cam), w) for w in self.map.mapped_walls]
        seen = [s for s in seen if s[0][0] >= p.min_wall_px]
        if seen:
            (_, uv), wall_track = max(seen, key=lambda s: s[0][0])
            support = self._verify_wall(image, uv)
            fr.counts["wall_support"] = round(support, 3)
            if support < p.wall_min_support:
                # the mapped wall is not where it should be (occluded, or the map is
                # wrong): it loses confidence and the detector looks again
                wall_track.miss()
                wall_track = None
        source = "map"
        if wall_track is None:
            # a mapped object in view implies its wall (SceneGraph.bind's rule): bind it
            # without detection, even when its floor line is out of the image
            for o in self.map.mapped_objects:
                parent = self.map.tracks.get(o.parent)
                if parent is not None and parent.in_map and \
                        self._predicted(o, fr) is not None:
                    wall_track, source = parent, "map (implied by " + o.id + ")"
                    break
        if wall_track is not None:
            fr.wall_track, fr.wall_pose = wall_track, wall_pose(wall_track)
            fr.walls[wall_track.id] = fr.wall_pose
            fr.wall_sig = (np.sqrt(wall_track.P[0, 0]), np.sqrt(wall_track.P[1, 1]))
            extra = {"support": fr.counts["wall_support"]} if source == "map" else None
            fr.records.append(self._wall_record(wall_track, source, extra=extra,
                                                pose=fr.wall_pose))
            if source == "map":
                wall_track.n_hits += 1         # verified top-down: no new measurement
                wall_track.misses = 0
                wall_track.confidence = 0.7 * wall_track.confidence + 0.3
        elif self.use_walls or self.objects:
            fr.counts["wall_detector"] = True
            wall = detect_wall(image, camera, cam, params=self.wall_params)
            if wall:
                wall_track, fr.wall_sig = self._fuse_wall(wall, cam, fr.stamp, fr.index)
                fr.wall_track = wall_track
                fr.wall_pose = wall_pose(wall_track) if wall_track.confirmed else wall.pose
                fr.records.append(self._wall_record(wall_track, "detector", wall))
        fr.times["wall"] = (time.perf_counter() - t0) * 1e3

    def _entity(self, fr: "_FrameState", entity: str) -> None:
        """Steps 2-4 for one target: predicted tracks top-down (bottom-up on their
        local samples where that fails), new ones on the line when due, fusion."""
        p = self.params
        camera, cam, wall_pose_bound, wall_track = fr.camera, fr.cam, fr.wall_pose, \
            fr.wall_track
        model = self.models[entity]
        t0 = time.perf_counter()
        preds = []
        for tr in self.map.objects(entity):
            uv = self._predicted(tr, fr)
            if uv is not None:
                preds.append(tr)
                fr.predicted.append({"track": tr.id, "entity": entity, "outline_px": uv})
        key = (wall_track.id if wall_track is not None else None, entity)
        due = self._search_due(key, fr.index, cam)
        if not preds and not due:
            return
        if due:
            self._searched[key] = (fr.index, cam.xyz[:2].copy(), _view_dir(cam))
        spaces = {}

        def space_of():
            # the pose space only when something is sensed bottom-up
            if not spaces:
                spaces[0] = build_pose_space(entity, model, self.ontology[entity].relations,
                                             camera, cam, wall=wall_pose_bound, far=p.far)
            return spaces[0]

        found, fallback = [], preds
        # verified top-down: measured (found), or verified by two opposite edges only
        # (partial: the position along the wall not measured) -- those have it measured
        # now and then from their window's Canny edges (one side's edge and a corner
        # may measure it), and count as found by their partial verification otherwise
        fast = [fr.fast[tr.id] for tr in preds if tr.id in fr.fast and
                fr.fast[tr.id].source == "top_down"]
        partial = {tr.id: fr.fast[tr.id] for tr in preds if tr.id in fr.fast and
                   fr.fast[tr.id].source != "top_down"}
        found.extend(fast)
        # a partial one is tried bottom-up every ``partial_bottom_up_every`` frames
        # (and while its track is young): that measures the position along the wall
        # often enough, and the other frames cost only the top-down check
        retry = set()
        for tid in partial:
            last = self._bottom_up.get(tid, -10 ** 9)
            young = self._measured.get(tid, 0) < p.partial_young_frames
            if fr.index - last >= (p.partial_young_every if young else
                                   p.partial_bottom_up_every):
                retry.add(tid)
                self._bottom_up[tid] = fr.index
        for tid in [t for t in partial if t not in retry]:
            found.append(partial.pop(tid))
        if p.partial_along:
            # their position along the wall (and height) from the window's Canny edges,
            # distance and yaw the wall's: no pose refinement (see ._along)
            fr.add_time("prime", t0)
            t0 = time.perf_counter()
            for tid in list(partial):
                tr = self.map.tracks[tid]
                f = self._measure_partial(fr, tr, partial[tid], model, entity)
                found.append(f if f is not None else partial[tid])
                del partial[tid]
            fr.add_time("track", t0)
            t0 = time.perf_counter()
        preds_slow = [tr for tr in preds if tr.id not in fr.fast or tr.id in partial]
        fallback = [tr for tr in preds_slow if tr.id not in partial]
        if not p.top_down:
            found.extend(partial.values())
        if fast and not preds_slow:
            fr.counts["top_down"] = fr.counts.get("top_down", 0) + len(preds)
            fr.counts["top_down_found"] = fr.counts.get("top_down_found", 0) + len(fast)
        if p.top_down and preds_slow:
            fr.add_time("prime", t0)
            t0 = time.perf_counter()
            fallback = []
            groups = {}
            for tr in preds_slow:               # one batch per wall the tracks lie on
                w = self._wall_of(tr, fr)
                key_w = None if w is None else (tuple(np.round(w.xyz, 9)),
                                                tuple(np.round(w.quat_xyzw, 9)))
                groups.setdefault(key_w, (w, []))[1].append(tr)
            for w, trs in groups.values():
                res_td = self._track_top_down(fr.image, trs, w, model, entity, camera, cam)
                for tr, f in zip(trs, res_td):
                    if f is None and tr.id in partial:
                        found.append(partial[tr.id])
                    elif f is None:
                        fallback.append(tr)
                    else:
                        found.append(f)
            fr.counts["top_down"] = fr.counts.get("top_down", 0) + len(preds)
            fr.counts["top_down_found"] = fr.counts.get("top_down_found", 0) + len(found)
            fr.add_time("track", t0)
            t0 = time.perf_counter()
        local = self._local_samples(fallback, space_of(), cam) if fallback else \
            PoseArray.empty()
        new = PoseArray.empty()
        if due and (wall_pose_bound is not None or p.unbound_search) and \
                not space_of().empty:
            fr.counts.setdefault("searched", []).append(entity)
            new = space_of().sample()
            if len(new) and preds:
                keep = np.ones(len(new), bool)
                for tr in preds:
                    keep &= np.linalg.norm(new.xyz[:, :2] - tr.x[:2], axis=1) > p.cover_m
                new = new[keep]
        fr.add_time("prime", t0)
        for kind, samples in (("local", local), ("new", new)):
            if len(samples) == 0:
                continue
            t0 = time.perf_counter()
            primed = prime(model, camera, cam, samples)
            fr.counts[kind] += len(primed)
            fr.add_time("prime", t0)
            if len(primed) == 0:
                continue
            t0 = time.perf_counter()
            res = sense(fr.image, primed, params=self.sense_params, validator=space_of(),
                        entity=entity)
            fr.add_time("sense", t0)
            found.extend(_Found.of(d, res.image_features, kind) for d in res.detections)
        # the same object found twice: keep the stronger
        found.sort(key=lambda f: -f.score)
        kept = []
        for f in found:
            if all(np.linalg.norm(f.pose_base.xyz - k.pose_base.xyz) > 0.05 for k in kept):
                kept.append(f)
        t0 = time.perf_counter()
        used = set()
        for d in kept:
            if d.track is not None and d.track.id not in used:
                tr, cov4 = d.track, d.meas.cov
                tr.add(d.meas)
                self.map.adopt(tr)
                used.add(tr.id)
            else:
                tr, cov4 = self._measure_and_associate(d, model, fr, used)
            if d.source != "top_down (partial)":
                self._measured[tr.id] = self._measured.get(tr.id, 0) + 1
            fr.records.append(d.to_dict(self.fixed_frame, track=tr.id, parent=tr.parent,
                                        covariance=covariance_6x6(cov4),
                                        extra={"status": tr.status}))
            fr.fitted.append({"track": tr.id, "entity": entity,
                              "outline_px": np.asarray(d.corners_px, float)})
        for tr in preds:
            if tr.id not in used:
                tr.miss()
            tr.n_predicted += 1
        for tr in list(self.map.objects(entity)):
            if tr.dropped:
                self.map.remove(tr.id)
        fr.add_time("fuse", t0)

    def _fast_top_down(self, fr: "_FrameState") -> None:
        """Mapped (confirmed) objects predicted in view, all entities at once: verified
        and refined from their predictions by the frame's gradient across their
        predicted outlines (:func:`._topdown.refine_top_down`); the verified ones go to
        ``fr.fast`` with their measurement, gated against their own track (a result
        outside the gate is not used: the object then goes the bottom-up way).
        Tentative tracks always go the bottom-up way (nothing unmapped is confirmed
        top-down)."""
        p = self.params
        camera, cam = fr.camera, fr.cam
        items, owners = [], []
        for entity in self.objects:
            model = self.models[entity]
            height, _ = self._height(entity)
            for tr in self.map.objects(entity):
                if not tr.in_map or self._predicted(tr, fr) is None:
                    continue
                wall = self._wall_of(tr, fr)
                across, pairs = self._outline[entity]
                if wall is not None:
                    r = wall.rotation.as_matrix()
                    a = wall.xyz + r @ np.array([model.thickness, 0.0, 0.0])
                    d = r[:, 1]
                    s = float((tr.x[:2] - a[:2]) @ d[:2])
                    th0 = np.r_[(a + s * d)[:2], tr.x[2], np.arctan2(r[1, 0], r[0, 0])]
                    basis = np.array([[d[0], 0.0], [d[1], 0.0], [0.0, 1.0], [0.0, 0.0]])
                    # the prediction is the prior: along the wall within the map's
                    # uncertainty (and tf's), so that where the image says little (a
                    # grazing view) the position stays the map's
                    rng = float(np.linalg.norm(tr.x[:3] - cam.xyz))
                    var_s = float(d[:2] @ tr.P[:2, :2] @ d[:2]) + p.tf_sigma_m ** 2 + \
                        (rng * p.tf_sigma_rad) ** 2
                    prior = np.array([max(p.fast_prior_k * np.sqrt(var_s),
                                          p.fast_prior_min_m), 0.05])
                else:
                    th0 = np.asarray(tr.x, float).copy()
                    basis = np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 0], [0, 0, 1.0]])
                    prior = np.array([0.05, 0.05, np.radians(10.0)])
                    across = np.zeros_like(across)
                # the silhouette of the plate as the refinement sees it: the outline
                # at the wall where the camera sees it (the model's band) and the
                # bevelled front face (as bpcsp.engine.visible_outline)
                items.append(TopDownItem(self._back[entity], model.edges, th0, basis,
                                         prior, across, float(model.thickness), pairs,
                                         self._front[entity]))
                owners.append((tr, entity, model, wall, height, th0))
        if not items:
            return
        results = refine_top_down(fr.image, camera, cam, items, p.fast)
        b = self.sense_params.border_px
        fr.counts["fast"] = len(items)
        for res, (tr, entity, model, wall, height, th0) in zip(results, owners):
            if not res.ok:
                fr.counts.setdefault("fast_rejected", []).append(
                    f"{tr.id}: {res.reason} (edges {np.round(res.edge_support, 2).tolist()})")
                continue
            th, c = res.theta, res.corners_px
            info4 = res.info4
            if res.partial and wall is not None:
                # two opposite edges only (along the wall: the top and bottom of a
                # cover whose sides do not show): the position along the wall is not
                # measured -- it stays the map's, and the measurement says nothing
                # about it
                d = wall.rotation.as_matrix()[:, 1]
                ds = float((th[:2] - th0[:2]) @ d[:2])
                th = th.copy()
                th[:2] -= ds * d[:2]
                c = project_params(camera, cam, model.points, th[None])[0]
                q = np.eye(4)
                q[:2, :2] -= np.outer(d[:2], d[:2])
                info4 = q.T @ info4 @ q
            _, tol = self._height(entity)
            if height is not None and abs(th[2] - height) > self.sense_params.height_relax * tol:
                continue
            if not (np.all(np.isfinite(c)) and c[:, 0].min() >= b and c[:, 1].min() >= b and
                    c[:, 0].max() <= camera.width - 1 - b and
                    c[:, 1].max() <= camera.height - 1 - b):
                continue
            held = th.copy()
            if wall is not None and height is not None:
                held[2] = height
            pose = _upright(held[:3], float(held[3]))
            checked = pose              # the refined height is in theta (th[2])
            basis3 = np.eye(4) if fr.wall_pose is None else _wall_basis(fr.wall_pose)
            info = basis3.T @ info4 @ basis3
            f = _Found(entity, pose, checked, float(res.support), c, res.n_points, None,
                       "top_down" if not res.partial else "top_down (partial)",
                       float(res.rms_px),
                       cov_info={"info": info, "sigma_px": res.sigma_px},
                       theta=th)
            meas = self._measurement(f, model, fr)
            if res.theta_data is not None and not res.partial and \
                    np.all(np.isfinite(res.theta_data)):
                # fused: what the image alone says (the prior was the map itself)
                meas.value = np.r_[res.theta_data[:2], meas.value[2:]]
            if tr.distance2(meas) > tr.params.gate ** 2:
                fr.counts.setdefault("fast_rejected", []).append("gate")
                continue
            f.track, f.meas = tr, meas
            fr.fast[tr.id] = f
        fr.counts["fast_found"] = len(fr.fast)

    @staticmethod
    def _pairs(model) -> tuple:
        """Opposite edges of the outline: (i, j) with parallel directions."""
        dirs = model.points[model.edges[:, 1]] - model.points[model.edges[:, 0]]
        dirs = dirs / np.maximum(np.linalg.norm(dirs, axis=1, keepdims=True), 1e-12)
        return tuple((i, j) for i in range(len(dirs)) for j in range(i + 1, len(dirs))
                     if abs(float(dirs[i] @ dirs[j])) > 0.99)

    @staticmethod
    def _across(model) -> np.ndarray:
        dirs = model.points[model.edges[:, 1]] - model.points[model.edges[:, 0]]
        return np.abs(dirs[:, 1]) < 0.7 * np.linalg.norm(dirs, axis=1)

    # -- pieces -------------------------------------------------------------------------
    def _search_due(self, key, index, cam) -> bool:
        """Whether new objects are searched for (wall, entity) in this frame: never
        searched, ``search_every`` frames ago, or the camera moved ``search_move_m`` or
        turned ``search_turn_rad`` since (new parts of the wall in view)."""
        p = self.params
        last = self._searched.get(key)
        if last is None:
            return True
        i, xy, view = last
        return (index - i >= p.search_every or
                np.linalg.norm(cam.xyz[:2] - xy) >= p.search_move_m or
                abs(wrap(_view_dir(cam) - view)) >= p.search_turn_rad)

    def _wall_of(self, tr: Track, fr: "_FrameState") -> Pose | None:
        """The wall a track is refined on: its own mapped parent, else the frame's."""
        parent = self.map.tracks.get(tr.parent) if tr.parent is not None else None
        if parent is not None and parent.in_map:
            if parent.id not in fr.walls:
                fr.walls[parent.id] = wall_pose(parent)
            return fr.walls[parent.id]
        return fr.wall_pose

    def _height(self, entity):
        if entity not in self._heights:
            h = self.ontology[entity].relation("height_above")
            self._heights[entity] = (h.value, h.tolerance) if h is not None else (None, None)
        return self._heights[entity]

    def _track_top_down(self, image, tracks: list, wall: Pose | None, model, entity,
                        camera, cam) -> list:
        """Mapped objects refined from their predictions against the image edges of
        the window they cover (no matching waves, no pose space): (s, z) on their
        wall, (x, y, yaw) off it; all of one wall in one batch.  Per track a _Found, or
        None when its refined outline is not supported or leaves the height band
        (then its local samples are sensed bottom-up)."""
        p = self.params
        if wall is not None:
            r = wall.rotation.as_matrix()
            a = wall.xyz + r @ np.array([model.thickness, 0.0, 0.0])
            d = r[:, 1]
            th0 = []
            for tr in tracks:
                s = float((tr.x[:2] - a[:2]) @ d[:2])
                th0.append(np.r_[(a + s * d)[:2], tr.x[2], wall.euler[0]])
            th0 = np.array(th0)
            basis = np.array([[d[0], 0.0], [d[1], 0.0], [0.0, 1.0], [0.0, 0.0]])
            kw = dict(basis=basis, prior_sigma=(0.05, 0.15))
        else:
            th0 = np.array([tr.x for tr in tracks], float)
            kw = dict(free=(True, True, False, True))
        out = [None] * len(tracks)
        uv = project_params(camera, cam, model.points, th0)
        ok = np.all(np.isfinite(uv), axis=(1, 2))
        if not ok.any():
            return out
        m = p.top_down_margin_px
        u, v = uv[ok][..., 0], uv[ok][..., 1]
        roi = (u.min() - m, v.min() - m, u.max() + m + 1, v.max() + m + 1)
        imf = extract_oriented_edges(image, self.sense_params.edges, roi=roi)
        if len(imf) == 0:
            return out
        idx = np.flatnonzero(ok)
        th, infos = refine_on_edges_batch(camera, cam, model.points, model.edges, th0[idx],
                                          imf.p1, imf.p2, rounds=p.top_down_rounds,
                                          max_dist_px=p.top_down_max_dist_px, **kw)
        found = self._verify_on_edges(th, [i["rms_px"] for i in infos], imf, model, entity,
                                      camera, cam, wall)
        for k, i in enumerate(idx):
            out[i] = found[k]
        return out

    def _verify_on_edges(self, th: np.ndarray, rms_px, imf, model, entity, camera, cam,
                         wall) -> list:
        """Refined poses (K, 4) checked against the window's image edges: the RMS, the
        height band, the image border, the outline's coverage (weighted by projected
        edge length) and, on a wall, an edge across it seen.  A _Found or None each."""
        p = self.params
        height, tol = self._height(entity)
        corners = project_params(camera, cam, model.points, th)
        score, support, cover = outline_coverages(corners, model.edges, imf,
                                             max_dist_px=self.sense_params.score_dist_px)
        b = self.sense_params.border_px
        across = self._outline[entity][0]
        out = []
        for k in range(len(th)):
            out.append(None)
            rms = rms_px[k]
            c = corners[k]
            if not np.isfinite(rms) or rms > p.top_down_max_rms_px:
                continue
            if height is not None and abs(th[k, 2] - height) > \
                    self.sense_params.height_relax * tol:
                continue
            if not (np.all(np.isfinite(c)) and c[:, 0].min() >= b and c[:, 1].min() >= b and
                    c[:, 0].max() <= camera.width - 1 - b and
                    c[:, 1].max() <= camera.height - 1 - b):
                continue
            # coverage weighted by the projected edge lengths: at a grazing view the
            # edges along the wall shrink to a few pixels and say little either way
            seen = cover[k] >= self.sense_params.min_edge_coverage
            lengths = np.linalg.norm(c[model.edges[:, 1]] - c[model.edges[:, 0]], axis=1)
            covered = float(cover[k] @ lengths)
            if covered < p.top_down_min_coverage * float(lengths.sum()) or \
                    covered < p.top_down_min_length_px:
                continue
            if wall is not None and not np.any(seen & across):
                # only edges along the wall are seen (a grazing view): they do not
                # hold the position along it, which then slides
                continue
            checked = Pose.from_euler(th[k, :3], yaw=float(th[k, 3]))
            held = th[k].copy()
            if wall is not None and height is not None:
                held[2] = height                   # as sense reports it: z held
            pose = Pose.from_euler(held[:3], yaw=float(held[3]))
            out[k] = _Found(entity, pose, checked, float(score[k]), c, int(len(support[k])),
                            imf, "top_down", float(rms))
        return out

    def _measure_partial(self, fr: "_FrameState", tr: Track, part: "_Found", model,
                         entity) -> "_Found | None":
        """A mapped object verified top-down by two opposite edges only: its position
        along its wall measured by the Canny edges across the wall in a window around
        its top-down outline (:func:`._along.refine_along`, within the interval
        ``k_sigma`` of its and tf's sigmas), verified as :meth:`_track_top_down`'s
        results; None where that does not verify."""
        p = self.params
        wall = self._wall_of(tr, fr)
        if wall is None or part.theta is None:
            return None
        camera, cam = fr.camera, fr.cam
        th = np.asarray(part.theta, float)
        uv = project_params(camera, cam, model.points, th[None])[0]
        if not np.all(np.isfinite(uv)):
            return None
        m = p.top_down_margin_px
        roi = (uv[:, 0].min() - m, uv[:, 1].min() - m, uv[:, 0].max() + m + 1,
               uv[:, 1].max() + m + 1)
        imf = extract_oriented_edges(fr.image, self.sense_params.edges, roi=roi)
        if len(imf) == 0:
            return None
        d = wall.rotation.as_matrix()[:, 1]
        rng = float(np.linalg.norm(tr.x[:3] - cam.xyz))
        var_s = float(d[:2] @ tr.P[:2, :2] @ d[:2]) + p.tf_sigma_m ** 2 + \
            (rng * p.tf_sigma_rad) ** 2
        h = float(np.clip(p.k_sigma * np.sqrt(var_s), p.min_window_m, p.max_window_m))
        # the back outline, as _track_top_down fits it (the silhouette with the bevel's
        # far edge moved the taped cover's measurements by a further ~1 mm the wrong way)
        res = refine_along(camera, cam, model.points, model.edges, self._outline[entity][0],
                           th, d, imf.p1, imf.p2, rounds=p.top_down_rounds,
                           max_dist_px=p.top_down_max_dist_px, max_shift_m=h)
        if res is None:
            return None
        th1, rms = res
        return self._verify_on_edges(th1[None], [rms], imf, model, entity, camera, cam,
                                     wall)[0]

    def _local_samples(self, preds, space, cam: Pose) -> PoseArray:
        """A few poses on the bound wall's line around each predicted track (or around
        its estimate, yaw kept, without a wall)."""
        p = self.params
        pos, yaws = [], []
        for tr in preds:
            x = tr.x
            rng = float(np.linalg.norm(x[:3] - cam.xyz))
            tf_var = p.tf_sigma_m ** 2 + (rng * p.tf_sigma_rad) ** 2
            if space.wall is not None and not space.empty:
                a, d = space._line()
                s = float((x[:3] - a) @ d)
                var_s = float(d[:2] @ tr.P[:2, :2] @ d[:2]) + tf_var
                h = float(np.clip(p.k_sigma * np.sqrt(var_s), p.min_window_m, p.max_window_m))
                ss = s + np.linspace(-h, h, max(1, p.local_samples)) \
                    if p.local_samples > 1 else np.array([s])
                pos.append(a[None] + ss[:, None] * d[None])
                yaws.append(np.full(len(ss), space.wall.euler[0]))
            else:
                pos.append(np.r_[x[:2], space.height if space.height else x[2]][None])
                yaws.append(np.array([x[3]]))
        if not pos:
            return PoseArray.empty()
        samples = PoseArray.from_euler(np.concatenate(pos), np.concatenate(yaws))
        return samples[space.check(samples).ok] if not space.empty else samples

    def _fuse_wall(self, wall, cam: Pose, stamp: float, index: int):
        """The wall detection as a (yaw, rho) measurement, gated and fused."""
        p = self.params
        yaw = float(wall.yaw)
        n = np.array([np.cos(yaw), np.sin(yaw)])
        u = np.array([-n[1], n[0]])
        rho = float(n @ wall.pose.xyz[:2])
        rng = float(wall.distance)
        sy = np.hypot(max(wall.yaw_sigma if np.isfinite(wall.yaw_sigma) else 0.0,
                          p.wall_sigma_floor[0]), p.tf_sigma_rad)
        sd = np.sqrt(max(wall.distance_sigma if np.isfinite(wall.distance_sigma) else 0.0,
                         p.wall_sigma_floor[1]) ** 2 + p.tf_sigma_m ** 2
                     + (rng * p.tf_sigma_rad) ** 2)
        # rho = n(yaw) . c - distance: its yaw derivative is u . c
        a = np.array([[1.0, 0.0], [float(u @ cam.xyz[:2]), -1.0]])
        cov = a @ np.diag([sy ** 2, sd ** 2]) @ a.T
        ext = None
        if wall.extent_base is not None:
            s_ends = np.asarray(wall.extent_base, float)[:, :2] @ u
            ext = (float(s_ends.min()), float(s_ends.max()))
        meas = Measurement(stamp, np.array([yaw, rho]), cov, cam.xyz[:2].copy(),
                           _view_dir(cam), index, ext)
        best, best_d = None, np.inf
        for tr in self.map.walls():
            d2 = tr.distance2(meas)
            if d2 <= tr.params.gate ** 2 and d2 < best_d:
                best, best_d = tr, d2
        if best is None:
            best = self.map.new_track("wall", "wall")
        best.add(meas)
        return best, (sy, sd)

    def _measure_and_associate(self, d: "_Found", model, fr: "_FrameState", used: set):
        """The detection as a measurement (its covariance from the image edges, the
        wall and tf), associated by entity and gate with a track, or a new one."""
        wall_track = fr.wall_track
        meas = self._measurement(d, model, fr)
        entity = d.entity
        best, best_d = None, np.inf
        for tr in self.map.objects(entity):
            if tr.id in used:
                continue
            d2 = tr.distance2(meas)
            if d2 <= tr.params.gate ** 2 and d2 < best_d:
                best, best_d = tr, d2
        if best is None:
            best = self.map.new_track(entity, "object",
                                      parent=wall_track.id if wall_track is not None else None)
            best.wall_offset = float(model.thickness)
        best.add(meas)
        self.map.adopt(best)
        used.add(best.id)
        return best, meas.cov

    def _measurement(self, d: "_Found", model, fr: "_FrameState") -> Measurement:
        """The detection as a measurement of (x, y, z, yaw): its covariance from the
        image edges (or the top-down residuals), the wall and tf."""
        p = self.params
        imf, entity, camera, cam = d.imf, d.entity, fr.camera, fr.cam
        wall_pose_bound, wall_sig = fr.wall_pose, fr.wall_sig
        stamp, index = fr.stamp, fr.index
        pc = d.pose_checked if d.pose_checked is not None else d.pose_base
        z = float(pc.xyz[2]) if np.isfinite(pc.xyz[2]) else float(d.pose_base.xyz[2])
        if d.theta is not None:
            z = float(d.theta[2])
        theta = np.r_[d.pose_base.xyz[:2], z, d.theta[3] if d.theta is not None
                      else d.pose_base.euler[0]]
        if d.cov_info is not None:
            cov_info = d.cov_info
        else:
            cov_info = edge_covariance(camera, cam, model, theta, imf.p1, imf.p2,
                                       wall=wall_pose_bound)
        height, tol = self._height(entity)
        hold = not p.fuse_height and height is not None
        if hold:
            theta[2] = height            # as the detection reports it (see TrackerParams)
        rng = float(np.linalg.norm(theta[:3] - cam.xyz))
        tf_var = p.tf_sigma_m ** 2 + (rng * p.tf_sigma_rad) ** 2
        cov4 = np.zeros((4, 4))
        if wall_pose_bound is not None:
            r = wall_pose_bound.rotation.as_matrix()
            nrm, dd = r[:2, 0], r[:2, 1]
            c = cov_info.get("info")
            if c is not None:
                # yaw is held to the wall's: the (s, z) covariance given the yaw, with
                # a weak prior (5 cm) where the edges say nothing (parallel edges only)
                sz = np.linalg.inv(cov_info["info"][:2, :2] + np.eye(2) / 0.05 ** 2)
            else:
                sz = np.diag([0.02 ** 2, 0.02 ** 2])
            sy, sn = wall_sig if wall_sig is not None else (np.radians(1.0), 0.01)
            cov4[:2, :2] = sz[0, 0] * np.outer(dd, dd) + sn ** 2 * np.outer(nrm, nrm)
            cov4[:2, 2] = cov4[2, :2] = sz[0, 1] * dd
            cov4[2, 2] = sz[1, 1]
            cov4[3, 3] = sy ** 2
        else:
            c = cov_info.get("info")
            if c is not None:
                prior = np.diag(1.0 / np.square([0.05, 0.05, 0.05, np.radians(10.0)]))
                cov4 = np.linalg.inv(cov_info["info"] + prior)
            else:
                cov4 = np.diag([0.02, 0.02, 0.02, np.radians(5)]) ** 2
        cov4 = cov4 + np.diag([tf_var, tf_var, tf_var, p.tf_sigma_rad ** 2])
        if hold:
            # not measured: the ontology's tolerance, uncorrelated
            cov4[2, :] = cov4[:, 2] = 0.0
            cov4[2, 2] = (0.5 * tol) ** 2
        cov4 = 0.5 * (cov4 + cov4.T)
        if not np.all(np.isfinite(cov4)) or np.linalg.eigvalsh(cov4)[0] <= 0:
            # the edges did not determine every component (parallel edges only): a
            # weak measurement
            cov4 = np.diag([0.02, 0.02, 0.02, np.radians(5.0)]) ** 2
        if fr.view_dir is None:
            fr.view_dir = _view_dir(cam)
        return Measurement(stamp, theta, cov4, cam.xyz[:2].copy(), fr.view_dir, index)

    def _wall_record(self, track: Track, source: str, wall=None, extra=None,
                     pose=None) -> dict:
        """The frame's wall: the detector's (its floor line in corners_px) or the
        mapped one bound without detection (no corners)."""
        pose = wall.pose if wall is not None else pose if pose is not None else \
            wall_pose(track)
        corners = None if wall is None else wall.bottom_line_px
        return detection_record("wall", pose, score=getattr(wall, "score", 1.0),
                                corners_px=corners,
                                n_features=int(getattr(wall, "n_points", 0)),
                                frame=self.fixed_frame, track=track.id,
                                extra={"status": track.status, "source": source,
                                       **(extra or {})})
