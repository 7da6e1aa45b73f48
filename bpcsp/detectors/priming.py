"""The priming detector: one target, one camera at one pose; primes once, senses many images.

A detector binds a target (model + constraints), a camera and a camera pose.  The
batch runner (:mod:`bpcsp.search`) keeps one per distinct camera pose and target.
"""

from __future__ import annotations

import copy
import math
import time
from dataclasses import dataclass, fields, is_dataclass, replace

import numpy as np

from ._attempts import add_times, merge_attempt, n_primed, recount
from ._hierarchy import HierarchyParams
from ._line_partial import relocate_edge_on, sense_line_partial
from ._line_sensing import sense_line_top_down, view_cosine
from ._own_wall_vote import OwnWallVote
from ._plate_check import check_plates, inner_features_seen, sockets_along_wall
from ._plate_view import foot_in_view, view_angle
from .baseline import BaselineParams, detect_baseline
from ._wall_hypotheses import own_wall, plane_offsets
from ._wall_lines import FROM_LINES, wall_yaw_from_lines
from ._unbound_rules import unbound_verdicts
from .wall import WallParams, WallResult, detect_wall, floor_past
from ..constraints import WallMounted, load_ontology, thesis_outlet_constraints
from ..engine import (PRIOR_SIGMA, SenseResult, SenseParams, detection_covariance,
                      params_from_poses, refine_on_edges_batch, visible_outline,
                      line_covariance, prime, sense, thesis_pose_samples)
from ..errors import InputError
from ..features import (FrameGradient, OrientedEdges, edge_extensions,
                        extract_oriented_edges, polarity_towards, segments_from_projection,
                        sense_edges, to_gray)
from ..geometry import Camera, Pose, PoseArray
from ..model import ObjectModel
from ..units import INCH

__all__ = ["Target", "get_target", "Detector", "METHODS", "BATCH_METHODS", "FALLBACKS",
           "default_method"]

#: Detection methods.
#:  priming         back-projective priming on the ontology's pose space (the sampler)
#:  priming-thesis  the thesis taken literally: the hard-coded 110-pose disc, free
#:                  solvePnP on the fit, the fixed roll/pitch/height check after
#:                  clustering, no refinement (DESIGN.md 8)
#:  baseline        the bottom-up quadrilateral detector (thesis 5.6)
#:  priming+wall    hierarchical (the default for targets that lie on a wall): detect
#:                  the wall, bind it, prime the target on the collapsed pose space (a
#:                  line along the wall); the unbound space when no wall is found
METHODS = ("priming+wall", "priming", "priming-thesis", "baseline")
BATCH_METHODS = METHODS
#: When the hierarchical search also searches the unbound pose space.
#:  own-wall  when no wall is found or the target is not on it; each candidate then
#:            votes for its own wall (the wall detector primed with its plane); where
#:            that wall is found and the target found again on its line, that is the
#:            result; otherwise a candidate is kept only with no wall in the frame and
#:            nothing contradicting a wall under it (Detector._no_wall_under)
#:  no-wall   only when no wall is found; its detections are kept as they are
#:  always    also when nothing is found on the wall
#:  never     never
FALLBACKS = ("own-wall", "no-wall", "always", "never")


#: the names a caller must set through :attr:`Detector.hierarchy`
_HIERARCHY_FIELDS = frozenset(f.name for f in fields(HierarchyParams))
#: the marker of a wall hypothesised square on to the camera (:meth:`Detector._square_on_wall`)
_SQUARE_ON = "square on"


def default_method(target: "Target") -> str:
    """``priming+wall`` for a target whose ontology entry puts it on a wall (the wall
    first is what makes the search precise and cheap), ``priming`` otherwise."""
    on = target.kind.relation("on") if target.kind is not None else None
    return "priming+wall" if on is not None and on.other == "wall" else "priming"


@dataclass(frozen=True)
class Target:
    """What to look for: an ontology entity and its model."""

    entity: str
    model: ObjectModel
    kind: object = None


def get_target(name, ontology=None) -> Target:
    if isinstance(name, Target):
        return name
    onto = ontology or load_ontology()
    if name not in onto or onto[name].model_name is None:
        raise InputError(f"unknown target {name!r}; known targets: {', '.join(onto.targets())}",
                         field="target")
    kind = onto[name]
    return Target(name, kind.model(), kind)


class Detector:
    """Find one target in images of one camera at one pose.

    Parameters
    ----------
    target : str or Target
        An ontology entity with a model (``outlet``, ``light_switch``, ...).
    camera : Camera
    camera_in_base : Pose
        Pose of camera_optical_frame in base_link.
    method : {"priming", "priming-thesis", "baseline"}
    scene : SceneGraph, optional
        The live constraints (bound walls); a fresh one from the ontology by default.
    samples : PoseArray, optional
        Override the pose-space samples (base_link).
    params : SenseParams or BaselineParams, optional
    fraction : float
        Sampler density: neighbouring back-projections this fraction of the wave-1
        tolerances apart (DESIGN.md 5).
    """

    def __init__(self, target, camera: Camera, camera_in_base: Pose, *,
                 method: str | None = None, scene=None, samples: PoseArray | None = None,
                 params=None, validator=None, ontology=None, fraction: float = 0.5,
                 fallback: str = "own-wall", wall_params=None,
                 hierarchy: HierarchyParams | None = None):
        from ..constraints import SceneGraph

        self.ontology = ontology or load_ontology()
        self.target = get_target(target, self.ontology)
        if method is None:
            custom = scene is not None or samples is not None or validator is not None
            method = "priming" if custom else default_method(self.target)
        if method not in METHODS:
            raise InputError(f"unknown method {method!r}; expected one of {', '.join(METHODS)}",
                             field="method")
        fallback = {True: "always", False: "never"}.get(fallback, fallback)
        if fallback not in FALLBACKS:
            raise InputError(f"expected {', '.join(map(repr, FALLBACKS))}, got {fallback!r}",
                             field="fallback")
        self.camera = camera
        self.camera_in_base = camera_in_base
        self.method = method
        self.fallback = fallback
        self.wall_params = wall_params
        #: what the wall-first search tries and what a candidate must show to be kept
        #: (:class:`HierarchyParams`)
        self.hierarchy = hierarchy if hierarchy is not None else HierarchyParams()
        self.scene = scene or SceneGraph(self.ontology, camera, camera_in_base)
        self.fraction = fraction
        # the unbound pose space is built when first used: the hierarchical method needs
        # it only when it falls back (1.6 ms per camera pose otherwise spent in a batch)
        self._pose_space = None
        if validator is not None:
            self._validator = validator
        elif method == "priming-thesis":
            h = self.target.kind.relation("height_above") if self.target.kind else None
            self._validator = thesis_outlet_constraints(*((h.value, h.tolerance) if h else ()))
        else:
            self._validator = None                 # the pose space itself, when built
        if params is None:
            if method == "baseline":
                params = BaselineParams()
            elif method == "priming-thesis":
                params = SenseParams(pose_method="pnp", validate_before_clustering=False,
                                     refine=False)
            else:
                params = SenseParams()
        self.params = params
        self._samples = samples
        self.primed = None
        self.prime_ms = 0.0

    def __setattr__(self, name, value):
        # the rules moved into HierarchyParams: setting one on the detector would be
        # silently ignored, so it is refused with the way to set it
        if name in _HIERARCHY_FIELDS:
            raise AttributeError(f"{name} is a HierarchyParams field: use detector.hierarchy"
                                 f" = dataclasses.replace(detector.hierarchy, {name}=...)")
        super().__setattr__(name, value)

    @property
    def pose_space(self):
        """The target's pose space in this detector's scene (built on first use)."""
        if self._pose_space is None:
            self._pose_space = self.scene.pose_space(self.target.entity)
        return self._pose_space

    @property
    def validator(self):
        """What judges a candidate: the pose space unless another was given."""
        return self._validator if self._validator is not None else self.pose_space

    def samples(self) -> PoseArray:
        if self._samples is not None:
            return self._samples
        if self.method == "priming-thesis":
            h = self.target.kind.relation("height_above") if self.target.kind else None
            return thesis_pose_samples(self.camera_in_base,
                                       height=h.value if h else 12 * INCH)
        return self.pose_space.sample(fraction=self.fraction)

    def prime(self):
        """Back-project the model at the pose-space samples (once per camera pose; the
        hierarchical method primes its unbound fallback here and each wall's line per
        image)."""
        t = time.perf_counter()
        self.primed = prime(self.target.model, self.camera, self.camera_in_base,
                            self.samples())
        self.prime_ms = (time.perf_counter() - t) * 1e3
        return self.primed

    def detect(self, image, *, wall=None):
        """Detections in ``image`` (a :class:`~bpcsp.engine.SenseResult`).

        An empty pose space (the camera cannot see where the target may be) gives an
        empty result whose ``counts["empty_pose_space"]`` holds the reason.  With the
        hierarchical method, ``wall`` (a :class:`~bpcsp.detectors.WallResult`) may be
        given when it was already detected in this image.
        """
        self.camera.check_image_size(image)
        gray = to_gray(image)
        self._frame_gradient = None        # this frame's, for the checks after a fit
        if self.method == "baseline":
            result = detect_baseline(gray, self.target.model, self.camera,
                                     self.camera_in_base, validator=self.validator,
                                     params=self.params, entity=self.target.entity)
        elif self.method == "priming+wall":
            self._frame_image = image      # the decoded frame: the wall detector reads colour
            try:
                result = self._detect_wall_first(gray, wall, image=image)
            finally:
                self._frame_image = None   # no frame kept past its detect()
        else:
            if self.primed is None:
                self.prime()
            result = sense(gray, self.primed, params=self.params, validator=self.validator,
                           entity=self.target.entity)
            if self.pose_space.empty:
                result.counts["empty_pose_space"] = self.pose_space.reason
        if self.hierarchy.report_covariance:
            self._attach_covariances(result)
        return result

    def _wall_frame(self, gray):
        """The frame the wall detector reads: the decoded one (its colour is evidence,
        bpcsp.detectors._colour_boundary, _wall_surface), ``gray`` outside detect()."""
        image = getattr(self, "_frame_image", None)
        return gray if image is None else image

    def _attach_covariances(self, result: SenseResult) -> None:
        """Each detection's pose covariance from the image edges it was fitted to
        (:func:`bpcsp.engine.detection_covariance`; on its wall's line when bound)."""
        if not result.detections:
            return
        imf = result.image_features
        wall = result.wall if result.parent == "wall" and result.wall else None
        prior = list(PRIOR_SIGMA)
        h = self.target.kind.relation("height_above") if self.target.kind else None
        if h is not None and h.tolerance > 0:
            prior[2] = h.tolerance / np.sqrt(3.0)      # uniform over the ontology's band
        for d in result.detections:
            # 4 px: edge on, the line sensor's measured edges lie up to the plate's
            # thickness off the model's outline
            d.covariance = detection_covariance(self.camera, self.camera_in_base,
                                                self.target.model, d, imf.p1, imf.p2,
                                                wall=wall, prior_sigma=prior,
                                                max_dist_px=4.0)
            if d.covariance is None and wall is not None:
                # placed on the line without fitted outline edges (taped, edge on)
                d.covariance = line_covariance(self.camera, self.camera_in_base,
                                               d.pose_base, wall, z_sigma=prior[2])

    def _verify(self, gray, result: SenseResult, wall=None, frame_wall=None) -> SenseResult:
        """The checks after a fit (in place; returns ``result``): on a wall, the joint
        evidence (score x the wall's confidence); everywhere, the outline's edges end
        at its corners, the model's inner features show near the fit and the plate is
        wall-mounted (not behind ``frame_wall``, a wall the frame shows, nor in the air
        over the floor).  Its time is added to ``result.times_ms["verify"]``."""
        hp = self.hierarchy
        t0 = time.perf_counter()
        if wall is not None:
            # a wall without a confidence (a caller's own, bound by hand) is trusted
            conf = getattr(wall, "confidence", None)
            _joint_evidence(result, hp.min_joint_evidence,
                            1.0 if conf is None else float(conf))
        grad = None                      # the frame's gradient, shared by the checks
        if hp.max_continuing_edges is not None:
            cont = _edges_end_at_corners(gray, result, hp.max_continuing_edges,
                                         reject=False)
            if cont and hp.plate_check is not None and hp.occluder_inner_seen:
                # a slat or rail in front of the plate continues its edges; its
                # sockets seen where the fit puts them say it is the plate
                grad = self._frame_grad(gray)
                seen = inner_features_seen(gray, self.target.model, self.camera,
                                           self.camera_in_base,
                                           [d.pose_base for d in cont], hp.plate_check,
                                           grad=grad)
                for d, s in zip(list(cont), seen):
                    if _inner_seen(s, hp.occluder_inner_seen):
                        del cont[d]
                    elif wall is not None and hp.occluder_reach and \
                            self._move_to_sockets(gray, d, grad):
                        del cont[d]
                        result.counts["occluder_moved"] = \
                            result.counts.get("occluder_moved", 0) + 1
            result.reject(cont)
        if hp.plate_check is not None and result.detections:
            grad = grad if grad is not None else self._frame_grad(gray)
            why = check_plates(gray, self.target.model, self.camera, self.camera_in_base,
                               [d.pose_base for d in result.detections], hp.plate_check,
                               grad=grad, edges_seen=[d.edges_seen for d in result.detections])
            result.reject({d: r for d, r in zip(result.detections, why) if r})
        if hp.wall_mounted is not None and result.detections:
            why = hp.wall_mounted.check(gray, self.camera, self.camera_in_base,
                                          [d.pose_base for d in result.detections],
                                          wall=frame_wall.pose if frame_wall else None,
                                          grad=grad)
            result.reject({d: r for d, r in zip(result.detections, why) if r})
        result.times_ms["verify"] = result.times_ms.get("verify", 0.0) + \
            (time.perf_counter() - t0) * 1e3
        return result

    def _move_to_sockets(self, gray, d, grad) -> bool:
        """Move detection ``d`` (on a bound wall, in place) to where its sockets show
        along the wall within ``hierarchy.occluder_reach`` of the plate's width
        (:func:`._plate_check.sockets_along_wall`, at least ``occluder_inner_seen``
        seen); False (not moved) where they show nowhere there."""
        hp = self.hierarchy
        model = self.target.model
        reach = float(hp.occluder_reach) * 2 * float(np.max(np.abs(model.points[:, 1])))
        hit = sockets_along_wall(gray, model, self.camera, self.camera_in_base,
                                 d.pose_base, reach, hp.plate_check, grad=grad)
        if hit is None or not _inner_seen(hit[1:], hp.occluder_inner_seen):
            return False
        xyz = np.array(hit[0], float)
        xyz[2] = float(d.pose_base.xyz[2])          # the wall's held height stays
        pose = PoseArray.from_euler(xyz[None], [float(d.pose_base.rpy[2])])
        if not self.validator.check(pose, self.camera_in_base).ok[0]:
            return False
        pb = pose[0]
        d.pose_base, d.pose_cam = pb, self.camera_in_base.inverse().compose(pb)
        d.pose_checked = pb
        d.corners_px = np.asarray(self.camera.project(model.points, d.pose_cam), float)
        d.outline_px = None                         # the old fit's outline, not this one's
        return True

    def _frame_grad(self, gray) -> FrameGradient:
        """The whole frame's gradient (its noise estimate is the frame's), once per
        frame: the checks run after every stage of the search (a roi around the plates
        put their edges into the noise estimate: 96 rooms TP 55.2 -> 52.1 %)."""
        cached = getattr(self, "_frame_gradient", None)
        if cached is not None and cached[0] is gray:
            return cached[1]
        g = FrameGradient.from_gray(gray)
        self._frame_gradient = (gray, g)
        return g

    def _search_on_wall(self, gray, w, times):
        """The target on wall ``w``'s line: bound in a copy of the scene, primed, sensed
        (top-down on the line first, :func:`._line_sensing.sense_line_top_down`; the
        bottom-up features and then the top-down rescue when that accepts nothing).
        Returns (result, the line's detector); adds the line's priming time to
        ``times["prime"]``."""
        hp = self.hierarchy
        from ..constraints import SceneGraph

        scene = SceneGraph(self.ontology, self.camera, self.camera_in_base)
        scene.bind("wall", w.pose)
        on_line = Detector(self.target, self.camera, self.camera_in_base, scene=scene,
                           params=self.params, ontology=self.ontology, fraction=self.fraction,
                           hierarchy=self.hierarchy)
        on_line.prime()
        found = None
        if hp.line_sensing is not None:
            t0 = time.perf_counter()
            found = sense_line_top_down(gray, on_line.primed, on_line.validator,
                                        self.target.entity, hp.line_sensing)
            if found is not None:
                # edge-on, a sliver that is not the predicted silhouette (tape over
                # the near bevel): the position from the inner features' dark slits
                relocate_edge_on(gray, on_line.primed, on_line.validator, found,
                                 hp.line_sensing)
                self._verify(gray, found, w)
            else:                                # nothing supported: the scan's time
                times["line_coarse"] = times.get("line_coarse", 0.0) + \
                    (time.perf_counter() - t0) * 1e3
        if found is None or not found.detections:
            # nothing measured top-down: the bottom-up features, then the rescue
            top = found
            found = self._verify(gray, on_line.detect(gray), w)
            if not found.detections and hp.topdown_rescue:
                bottom_up = found
                found = self._verify(gray, _sense_top_down(gray, on_line, found), w)
                if found is not bottom_up:        # keep what bottom-up rejected
                    found.rejected = bottom_up.rejected + found.rejected
                    recount(found)
            if top is not None:
                found.rejected = top.rejected + found.rejected
                add_times(found.times_ms, top.times_ms)
        if not found.detections and hp.line_sensing is not None:
            # a partly hidden cover: two opposite edges and its inner features
            part = sense_line_partial(gray, on_line.primed, on_line.validator,
                                      self.target.entity, hp.line_sensing,
                                      frame=self._wall_frame(gray))
            if part is not None:
                self._verify(gray, part, w)
                if part.detections:
                    part.rejected = found.rejected + part.rejected
                    add_times(part.times_ms, found.times_ms)
                    recount(part)
                    found = part
                else:                      # keep what it rejected, and its time
                    found.rejected = found.rejected + part.rejected
                    add_times(found.times_ms, part.times_ms)
                    recount(found)
        times["prime"] = times.get("prime", 0.0) + on_line.prime_ms
        self._primed_on_walls = getattr(self, "_primed_on_walls", 0) + n_primed(on_line)
        log = getattr(self, "_walls_searched", None)
        if log is not None:
            log.append(_wall_entry(self.camera_in_base, w, held=len(found.detections)))
        return found, on_line

    def _no_wall_under(self, gray, d, wall) -> str | None:
        """Why a plate whose own wall was not found cannot be on a wall, or None when
        nothing contradicts it: it stands behind the wall the frame shows, or the
        floor's texture continues above its wall's foot (in the air over the floor)."""
        hp = self.hierarchy
        if wall and hp.reject_behind_wall:
            # the wall frame's +X points into the room, toward the camera
            behind = (hp.wall_mounted or WallMounted()).behind_wall([d.pose_base],
                                                                       wall.pose)[0]
            if behind is not None:
                return behind
        if wall and not hp.keep_unconfirmed and not self._plate_seen(gray, d):
            return "not on the wall found, and no wall found under it"
        foot = foot_in_view(self.camera, self.camera_in_base, d.pose_base)
        lever = self._height_leverage(d.pose_base)
        if not wall and lever > hp.min_unsupported_leverage and not foot:
            seen = view_angle(self.camera_in_base, d.pose_base)
            if seen > hp.max_unsupported_view_deg:
                return (f"seen {seen:.0f} deg from its normal with no wall in view: its "
                        f"range rests on the held height, {lever:.0f} m of range per m of "
                        "height")
            if d.score < hp.min_unsupported_score:
                return (f"score {d.score:.2f} < {hp.min_unsupported_score} with no wall "
                        f"in view and the held height's leverage {lever:.0f}")
        if foot and floor_past(gray, self.camera, self.camera_in_base, d.pose_base,
                               params=self.wall_params):
            return "the floor continues past its wall's foot"
        return None

    def _mirrored(self, gray, found: SenseResult, on_line, w, times):
        """(found, on_line, w), or the search on the mirrored wall when the plate scores
        better there.  Seen obliquely, a small plate's outline is nearly the same turned
        either way about the line of sight (only its perspective taper differs), and a
        weak wall -- a box's edge across the room, a side wall -- can hold a fit of the
        plate turned the other way: the plate's normal mirrored about the line of sight
        primes the wall detector (:func:`own_wall`), and the joint evidence on the two
        walls (the plate's score times the wall's confidence) votes.  Only on a wall of
        confidence below ``hierarchy.mirror_below_confidence`` and a plate seen between
        ``hierarchy.mirror_view_deg`` degrees from its normal."""
        hp = self.hierarchy
        if hp.mirror_below_confidence is None or not isinstance(w, WallResult) or \
                not float(w.confidence) < hp.mirror_below_confidence:
            return found, on_line, w
        d = max(found.detections, key=lambda d: d.score)
        lo, hi = hp.mirror_view_deg
        if not lo < view_angle(self.camera_in_base, d.pose_base) < hi:
            return found, on_line, w
        c = np.asarray(self.camera_in_base.xyz[:2], float)
        at = np.asarray(d.pose_base.xyz, float)
        v = c - at[:2]
        v = v / max(float(np.linalg.norm(v)), 1e-9)
        yaw = float(d.pose_base.euler[0])
        n = np.array([np.cos(yaw), np.sin(yaw)])
        m = 2.0 * float(n @ v) * v - n
        plate = Pose.from_euler(at, yaw=float(np.arctan2(m[1], m[0])))
        t0 = time.perf_counter()
        wp = self.wall_params or WallParams()
        own = own_wall(self._wall_frame(gray), self.camera, self.camera_in_base, plate, params=wp)
        times["wall"] = times.get("wall", 0.0) + (time.perf_counter() - t0) * 1e3
        if not own:
            return found, on_line, w
        own.details["from"] = "own wall, the plate mirrored about the line of sight"
        again, line2 = self._search_on_wall(gray, own, times)
        # the vote: each wall's joint evidence, the plate's score on it times the
        # wall's confidence (the score alone is nearly the same either way)
        first = d.score * float(w.confidence)
        other = max((a.score for a in again.detections), default=float("nan")) * \
            float(own.confidence)
        if not other > first:
            merge_attempt(found, again, f"on_wall: on the mirrored wall, joint evidence "
                                         f"{other:.3f} <= {first:.3f} on the first",
                           loser_first=False)
            return found, on_line, w
        merge_attempt(again, found, f"on_wall: the plate mirrored about the line of "
                                     f"sight, joint evidence {other:.3f} > {first:.3f}")
        again.counts["mirrored"] = True
        return again, line2, own

    def _parallel_wall(self, gray, d, wall, wp) -> WallResult | None:
        """The wall under candidate ``d`` at the frame wall's yaw (:func:`own_wall`
        primed with ``d`` turned to it), when ``d``'s own yaw differs from that by
        more than ``hierarchy.parallel_yaw_deg`` [0] and less than [1] degrees and the wall
        found is not the frame wall again (``hierarchy.min_parallel_offset_m``); else None."""
        hp = self.hierarchy
        if hp.parallel_yaw_deg is None:
            return None
        lo, hi = hp.parallel_yaw_deg
        yw = float(wall.pose.euler[0])
        yd = float(d.pose_base.euler[0])
        dy = (yw - yd + np.pi) % (2 * np.pi) - np.pi
        if abs(dy) > np.pi / 2:                # the wall's normal faces the other way
            yw += np.pi
            dy = (yw - yd + np.pi) % (2 * np.pi) - np.pi
        if not lo < abs(np.degrees(dy)) < hi:
            return None
        plate = Pose.from_euler(np.asarray(d.pose_base.xyz, float), yaw=yw)
        w = own_wall(self._wall_frame(gray), self.camera, self.camera_in_base, plate, params=wp)
        if not w:
            return None
        d_off, y_off = plane_offsets(self.camera_in_base, wall.pose, w.pose)
        if abs(d_off) < hp.min_parallel_offset_m and y_off < 1.0:
            # the frame wall again: searched already, it held nothing (on the 600
            # protocol images a second search 4 mm off it put a fit 32 cm along the
            # wall from an edge-on cover)
            return None
        w.details["from"] = "own wall at the frame wall's yaw"
        return w

    def _all_sockets_seen(self, gray, d) -> bool:
        """Whether candidate ``d`` shows all of the model's key inner features (at
        least ``hierarchy.min_sockets_for_own_wall`` of them measurable: an outlet's two
        sockets) near its fit (:func:`._plate_check.inner_features_seen`)."""
        hp = self.hierarchy
        if hp.min_sockets_for_own_wall is None or hp.plate_check is None:
            return False
        s = inner_features_seen(gray, self.target.model, self.camera, self.camera_in_base,
                                [d.pose_base], hp.plate_check,
                                grad=self._frame_grad(gray))[0]
        return s is not None and s[0] >= hp.min_sockets_for_own_wall and s[1] >= s[0]

    def _plate_seen(self, gray, d) -> bool:
        """Whether candidate ``d`` shows at least ``hierarchy.unconfirmed_inner_seen`` of the
        model's key inner features (its sockets; all when fewer are measurable) near its
        fit and scores at least ``hierarchy.min_seen_unconfirmed_score``: what a
        wall found in the frame but holding no target (a box's edge, a side wall)
        cannot veto (issue 16: a wall no object lies on is not made the default)."""
        hp = self.hierarchy
        if hp.min_seen_unconfirmed_score is None or hp.plate_check is None or \
                not d.score >= hp.min_seen_unconfirmed_score:
            return False
        s = inner_features_seen(gray, self.target.model, self.camera, self.camera_in_base,
                                [d.pose_base], hp.plate_check,
                                grad=self._frame_grad(gray))[0]
        return _inner_seen(s, hp.unconfirmed_inner_seen)

    def _height_leverage(self, plate: Pose) -> float:
        """Metres of range per metre of height error when the range comes from the held
        height: range / |camera height - the plate's height| (inf when level)."""
        c = np.asarray(self.camera_in_base.xyz, float)
        at = np.asarray(plate.xyz, float)
        dz = abs(float(c[2] - at[2]))
        rng = float(np.linalg.norm(at[:2] - c[:2]))
        return rng / dz if dz > 1e-6 else float("inf")

    def _sigma_along(self, unbound: SenseResult, d, direction) -> float:
        """Candidate ``d``'s position sigma along the unit ``direction`` (m), from its
        covariance on the unbound search's image edges; 0.05 where that is unknown."""
        imf = unbound.image_features
        cov = detection_covariance(self.camera, self.camera_in_base, self.target.model, d,
                                   imf.p1, imf.p2, max_dist_px=4.0)
        sd = float(np.sqrt(direction @ cov[:3, :3] @ direction)) if cov is not None \
            else float("nan")
        return sd if np.isfinite(sd) and sd > 0 else 0.05

    def _wall_from_lines(self, unbound: SenseResult, d) -> WallResult | None:
        """The wall under candidate ``d`` from the frame's horizontal wall lines (the
        ceiling line, a rail; :func:`._wall_lines.wall_yaw_from_lines`) where its foot
        is out of view, through the candidate's own position; None if none."""
        imf = unbound.image_features
        got = wall_yaw_from_lines(imf.p1, imf.p2, self.camera, self.camera_in_base,
                                  d.pose_base, self.hierarchy.wall_lines)
        if got is None:
            return None
        # the wall's distance is the candidate's own: as uncertain as its range
        normal = got["wall"].rotation.as_matrix()[:, 0]
        turned = abs(float(np.degrees((got["yaw"] - d.pose_base.euler[0] + np.pi)
                                      % (2 * np.pi) - np.pi)))
        return WallResult(got["wall"], score=min(1.0, got["support_px"] / 400.0),
                          distance_sigma=self._sigma_along(unbound, d, normal),
                          yaw_sigma=np.radians(0.5),
                          reason=f"the yaw of {got['n_segments']} horizontal wall line(s) "
                                 f"({got['support_px']:.0f} px), the foot out of view",
                          confidence=0.5,
                          details={"from": FROM_LINES, "turned_deg": turned})

    def _square_on_wall(self, unbound: SenseResult, d, wall) -> WallResult | None:
        """A wall facing the camera through a fit rejected as edge on with no wall in
        view, or None.  Seen square on, a small plate's yaw is barely observable and
        its fit can turn onto one of its long sides (a sliver, ~80 degrees off): the
        hypothesis that the plate faces the camera is what the search on this wall's
        line then tests; its yaw is reported with the uncertainty of that guess
        (``hierarchy.square_on_yaw_sigma_deg``)."""
        hp = self.hierarchy
        if wall or hp.square_on_yaw_sigma_deg is None or \
                not str(d.reason or "").startswith("on_wall: seen ") or \
                foot_in_view(self.camera, self.camera_in_base, d.pose_base):
            return None
        c = np.asarray(self.camera_in_base.xyz, float)
        at = np.asarray(d.pose_base.xyz, float)
        yaw = float(np.arctan2(c[1] - at[1], c[0] - at[0]))
        to_cam = np.array([np.cos(yaw), np.sin(yaw), 0.0])
        return WallResult(Pose.from_euler([at[0], at[1], 0.0], yaw=yaw), score=0.5,
                          distance_sigma=self._sigma_along(unbound, d, to_cam),
                          yaw_sigma=np.radians(hp.square_on_yaw_sigma_deg),
                          reason="square on to the camera through a fit seen edge on, "
                                 "no wall in view", confidence=0.5,
                          details={"from": _SQUARE_ON})

    def _guessed(self, gray, unbound, found, on_line, own, times):
        """(found, on_line, own), re-ranged (:meth:`_reranged`) when ``own`` is a
        guessed wall (from lines or square on), else as given."""
        if own.details.get("from") not in (FROM_LINES, _SQUARE_ON):
            return self._rerange_bound(gray, found, on_line, own, times)
        again = self._reranged(gray, unbound, found, own, times)
        if again is None:
            return found, on_line, own
        merge_attempt(again[0], found, "on_wall: the plate scored on its guessed wall "
                                        "moved where its outline puts it")
        return again

    def _rerange_bound(self, gray, found: SenseResult, on_line, w: WallResult, times):
        """(found, on_line, w) after the plate votes on the wall it was found on: a
        wall from the frame (or the plate's own-wall vote) bound 15-60 cm off the true
        one -- a box's or a table's front edge taken for its foot -- still gives a fit
        on its line, the plate's outline drawn a few pixels too small or too large.
        The plate's outline, refined with its distance from the wall free (the frame's
        edges around it, :meth:`_reranged`), says where its own wall is; when that
        disagrees with ``w`` by more than ``hierarchy.rerange_sigmas`` of both estimates
        combined, the wall is moved to the outline's and the target searched again on
        the moved line.  What is found there replaces the first search's result only
        when the plate scores higher there (the first search's detections then go to
        the rejected ones, and the other way round)."""
        hp = self.hierarchy
        if hp.rerange_sigmas is None or not found.detections or \
                not isinstance(w, WallResult) or w.details.get("from") in (FROM_LINES, _SQUARE_ON):
            return found, on_line, w
        d = max(found.detections, key=lambda d: d.score)
        if view_angle(self.camera_in_base, d.pose_base) > hp.max_rerange_view_deg:
            return found, on_line, w         # edge on, the outline's scale says little
        corners = np.asarray(d.corners_px, float)
        if not corners.size or not np.all(np.isfinite(corners)):
            return found, on_line, w
        pad = max(12.0, 0.5 * float(np.ptp(corners[:, 1])))
        lo, hi = corners.min(0) - pad, corners.max(0) + pad
        t0 = time.perf_counter()
        imf = extract_oriented_edges(gray, self.params.edges,
                                     roi=(lo[0], lo[1], hi[0], hi[1]))
        times["verify"] = times.get("verify", 0.0) + (time.perf_counter() - t0) * 1e3
        if not len(imf):
            return found, on_line, w
        holder = SenseResult([], [], {}, {}, imf)
        again = self._reranged(gray, holder, found, w, times, robust=hp.rerange_sigmas)
        if again is None:
            return found, on_line, w
        best = max(a.score for a in again[0].detections)
        if not best > d.score:
            # the plate's evidence votes between the two walls: the moved one must
            # explain the plate better than the wall it was found on
            merge_attempt(found, again[0], f"on_wall: re-ranged by its outline, scored "
                                            f"{best:.2f} <= {d.score:.2f} on the wall it "
                                            "was found on", loser_first=False)
            return found, on_line, w
        merge_attempt(again[0], found, f"on_wall: scored {d.score:.2f} < {best:.2f} on "
                                        "the wall re-ranged by its outline")
        again[0].counts["reranged_m"] = again[2].details.get("reranged_m")
        return again

    def _reprimed(self, gray, d, moved: WallResult, s_scale: float, times):
        """The wall detector primed with plate ``d`` moved onto wall ``moved`` (where
        its outline puts it): the wall it finds there when that lies within two of the
        outline's sigmas (``s_scale``) plus 2 cm of ``moved`` and within 3 degrees, else
        None.  The outline fixes the wall to a few centimetres at 2 m; the foot, where
        it shows, to a few millimetres."""
        R = moved.pose.rotation.as_matrix()
        xyz = np.asarray(d.pose_base.xyz, float) + R[:, 0] * np.array([1.0, 1.0, 0.0]) * \
            float(moved.details.get("reranged_m", 0.0))
        plate = Pose(xyz, d.pose_base.quat_xyzw)
        t0 = time.perf_counter()
        w = own_wall(self._wall_frame(gray), self.camera, self.camera_in_base, plate,
                     params=self.wall_params or WallParams())
        times["wall"] = times.get("wall", 0.0) + (time.perf_counter() - t0) * 1e3
        if not w:
            return None
        d_off, y_off = plane_offsets(self.camera_in_base, moved.pose, w.pose)
        if abs(d_off) > 2.0 * s_scale + 0.02 or y_off > 3.0:
            return None
        w.details["from"] = w.details.get("from") or "re-primed by the plate's outline"
        w.details["reranged_m"] = moved.details.get("reranged_m")
        return w

    def _reranged(self, gray, unbound: SenseResult, found: SenseResult, own: WallResult,
                  times, robust: float | None = None):
        """The search on a guessed wall (from lines or square on: its distance is the
        candidate's, as uncertain as that candidate's range) done again on the wall
        moved to where the found plate's own outline puts it: one refinement of the
        plate's distance from the wall's plane, along-wall position and height against
        the image edges (the yaw held at the wall's), then the line search on the moved
        wall.  Returns (result, line detector, wall), or None when the moved search
        finds nothing (its rejected candidates and time go into ``found``) or the
        plate's outline does not move the wall.

        ``robust`` (a number of sigmas; :meth:`_rerange_bound`): the wall is one found
        in the frame, taken as found (its ``distance_sigma``, at least 1 cm; unknown:
        never moved) and moved only when the outline puts the plate more than
        ``robust`` sigmas of both estimates combined off it -- then all the way to
        where the outline puts it, re-primed there (:meth:`_reprimed`).  None: the
        guess and the outline fused by their variances."""
        d = max(found.detections, key=lambda d: d.score)
        imf = unbound.image_features
        if imf is None or len(imf) == 0:
            return None
        th0 = params_from_poses(PoseArray.from_poses([d.pose_base]))
        R = own.pose.rotation.as_matrix()
        normal, along = R[:, 0], R[:, 1]
        basis = np.array([[normal[0], along[0], 0.0], [normal[1], along[1], 0.0],
                          [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]])
        model = self.target.model
        pts, edges = visible_outline(model, self.camera, self.camera_in_base, th0)
        t0 = time.perf_counter()
        # the outline alone (a wide prior): the guess enters once, in the fusion below
        th, infos = refine_on_edges_batch(self.camera, self.camera_in_base, pts, edges, th0,
                                          imf.p1, imf.p2, basis=basis, rounds=3,
                                          max_dist_px=4.0, prior_sigma=(0.5, 0.05, 0.1))
        times["wall"] = times.get("wall", 0.0) + (time.perf_counter() - t0) * 1e3
        shift = float(normal[:2] @ (th[0, :2] - th0[0, :2]))
        # two estimates of the wall's distance, fused by their variances: the guess
        # (own.distance_sigma) and the plate's outline, whose scale fixes its range to
        # scale_sigma_px of its image height -- along the wall's normal that is the
        # range's sigma times the cosine of the view angle
        c = np.asarray(self.camera_in_base.xyz, float)
        rng = float(np.linalg.norm(np.asarray(d.pose_base.xyz, float) - c))
        corners = np.asarray(d.corners_px, float)
        height_px = float(np.ptp(corners[:, 1])) if corners.size else float("nan")
        cos_view = abs(float(view_cosine(self.camera_in_base, d.pose_base.xyz,
                                         own.pose.euler[0])))
        s_scale = rng * self.hierarchy.scale_sigma_px / height_px * max(cos_view, 0.1)
        s_guess = float(own.distance_sigma)
        if robust is not None and np.isfinite(s_guess):
            s_guess = max(s_guess, 0.01)    # a fit's sigma, not below a centimetre
        # an unknown sigma (NaN, inf) stays unknown -- as large as can be: nothing the
        # outline says contradicts such a wall, and it is not moved (below)
        if not (np.isfinite(shift) and np.isfinite(s_scale) and s_scale > 0 and
                np.isfinite(s_guess) and s_guess > 0):
            return None
        w_guess = s_guess ** 2 / (s_guess ** 2 + s_scale ** 2)
        if robust is not None:
            # a wall taken as found: moved only when the outline contradicts it, and
            # then to where the outline puts the plate (the wall was an outlier)
            if not abs(shift) > robust * np.hypot(s_guess, s_scale):
                return None
            w_guess = 1.0
        shift *= w_guess
        if not abs(shift) >= 0.01:
            return None
        moved = replace(own, pose=Pose.from_euler(np.asarray(own.pose.xyz, float)
                                                  + shift * normal * np.array([1, 1, 0]),
                                                  yaw=float(own.pose.euler[0])),
                        distance_sigma=float(np.sqrt(w_guess) * s_scale),
                        details=dict(own.details, reranged_m=round(shift, 4),
                                     **{"from": f"{own.details.get('from') or 'wall'}, "
                                                "re-ranged by its outline"}))
        if robust is not None:
            reprimed = self._reprimed(gray, d, moved, s_scale, times)
            keep = self.hierarchy.rerange_keep_confidence
            if reprimed is None and keep is not None and own.confidence >= keep:
                # a wall the frame shows with this confidence, and no foot where the
                # outline puts the plate: the outline's scale (its rim, bevel and
                # shadow) is the weaker evidence -- the wall stays
                return None
            moved = reprimed or moved
        again, on_line = self._search_on_wall(gray, moved, times)
        if not again.detections:
            merge_attempt(found, again, "", loser_first=False)   # nothing to reject
            return None
        return again, on_line, moved

    def _own_wall_vote(self, gray, unbound: SenseResult, wall, times, *, max_votes: int = 3):
        """The target's own evidence votes for the wall it lies on (issue 16).

        Each candidate of the unbound search (best first, at most ``max_votes``) primes
        the wall detector with its own plane (:func:`detect_wall` ``near=``); when that
        wall is found and the target is found again on its line, what is found there is
        the result, with that wall (``counts["fallback"] = "own wall"``), and every other
        candidate is rejected (``on_wall: ...``).  A candidate whose wall is not found is
        rejected when a wall was found in the frame (it is not on it, and nothing under
        it is a wall; unless ``keep_unconfirmed``), else kept as the unbound search gave
        it unless something contradicts a wall there (:meth:`_no_wall_under`); beyond
        ``max_votes`` candidates are kept or rejected by the same rule unvoted.  The
        failed searches' rejected candidates and times are kept in the result.
        """
        return OwnWallVote(self, gray, unbound, wall, times).run(max_votes)

    def _detect_wall_first(self, gray, wall=None, image=None):
        """The hierarchical search for this target: the wall, then the target on the
        wall's line (bound in a copy of the scene), the unbound space by ``fallback``.
        ``times_ms`` includes the wall ("wall") and the line's priming ("prime")."""
        hp = self.hierarchy
        times = {}
        self.line_detector = None                 # this image's, not the last one's
        self._walls_searched = []                 # every wall searched, in order
        if wall is None:
            t0 = time.perf_counter()
            wall = detect_wall(gray if image is None else image, self.camera,
                               self.camera_in_base, params=self.wall_params)
            times["wall"] = (time.perf_counter() - t0) * 1e3
        if wall and isinstance(getattr(wall, "details", None), dict) and \
                "from" not in wall.details:
            # a copy: the caller's wall is shared by every target of a search
            wall = _with_details(wall, **{"from": "frame"})
        result = None
        # the wall hypotheses, best first: the target's own evidence votes -- the first
        # wall the target is found on is the one it lies on (issue 16)
        walls = ([wall] + list(getattr(wall, "alternatives", ()))[:hp.max_alternatives]
                 if wall else [])
        self._primed_on_walls = 0                 # every line searched, re-ranged or not
        for k, w in enumerate(walls):
            found, on_line = self._search_on_wall(gray, w, times)
            if found.detections:
                found, on_line, w = self._rerange_bound(gray, found, on_line, w, times)
            if found.detections and k == 0:
                found, on_line, w = self._mirrored(gray, found, on_line, w, times)
            if result is not None:               # the time of every attempt counts
                add_times(found.times_ms, result.times_ms)
            found.counts["backprojections_on_wall"] = self._primed_on_walls
            found.wall, found.parent = w, "wall"
            found.counts["wall_hypothesis"] = k
            result, self.line_detector = found, on_line
            if found.detections:
                break
        if result is not None and not result.detections and len(walls) > 1:
            result.wall = wall                   # none holds it: report the best wall
        if result is None and self.fallback != "never" or result is not None and \
                self.fallback in ("always", "own-wall") and not result.detections:
            # no wall (or, with "always", nothing on it): the unbound pose space, primed
            # once for this camera pose and reused for every image
            first = result
            if self.primed is None:
                self.prime()
                times["prime"] = times.get("prime", 0.0) + self.prime_ms
            result = sense(gray, self.primed, params=self.params, validator=self.validator,
                           entity=self.target.entity)
            if self.pose_space.empty:
                result.counts["empty_pose_space"] = self.pose_space.reason
            result.wall = wall if wall else None
            # not frame_wall=wall: a plate behind a wrongly bound wall (a box's edge) is
            # the true one, found again on its own wall by the vote
            self._verify(gray, result)
            if self.fallback == "own-wall":
                result = self._own_wall_vote(gray, result, wall, times)
            own = bool(result.counts.get("wall_from_target"))
            if first is not None:
                result.counts.setdefault("fallback", "unbound pose space")
                result.counts["backprojections_on_wall"] = \
                    first.counts["backprojections_on_wall"] + \
                    (result.counts.get("backprojections_on_wall", 0) if own else 0)
                result.rejected = first.rejected + result.rejected
                recount(result)
                add_times(result.times_ms, first.times_ms)   # both attempts' time counts
        elif result is None:
            result = SenseResult([], [], {"no_wall": getattr(wall, "reason", "")}, {},
                                 OrientedEdges.empty(self.camera.width))
        if not result.detections and hp.alternatives_last and \
                (wall or getattr(wall, "alternatives", ())):
            # the frame's other hypotheses; where none was clearly a wall (none bound),
            # all of them, the best included
            result = self._on_alternatives(gray, wall, result, times)
        own = bool(result.counts.get("wall_from_target"))
        weak_own = own and hp.min_confident_own_wall is not None and \
            not float(getattr(result.wall, "confidence", 0.0)) >= hp.min_confident_own_wall
        if result.detections and (weak_own or getattr(result, "parent", None) != "wall"):
            # an outlet no wall holds -- or only the wall its own plane primed: its
            # outline's score; unbound, no better plate it contradicts (issue 16 item 3)
            result.reject(unbound_verdicts(result.detections, hp, pairs=not own))
            if own and not result.detections:
                result.counts["unheld_wall"] = "the target that primed it rejected"
                result.wall, result.parent = None, None
        if wall is not None and not wall and not result.counts.get("wall_from_target"):
            result.counts["no_wall"] = wall.reason
        if result.wall and isinstance(getattr(result.wall, "details", None), dict):
            # what the record says of the hierarchy: the frame's wall hypotheses (their
            # confidence) and every wall the target was searched on, with what it held
            # with every target's own: on a copy, never the wall a search shares
            result.wall = _with_details(result.wall, considered={
                "frame": [_wall_entry(self.camera_in_base, h)
                          for h in (wall.hypotheses if wall is not None else [])],
                "searched": list(self._walls_searched),
                "chosen_by": str(result.counts.get("fallback") or "frame wall")})
        if result.wall and getattr(result, "parent", None) != "wall":
            # the wall holds no target: reported only where no plate found off it
            # contradicts it (and, report_unheld_wall False, not at all)
            if result.detections and hp.drop_contradicted_wall:
                result.counts["unheld_wall"] = "the target was found off it"
                result.wall = None
            elif not result.detections and not hp.report_unheld_wall:
                result.counts["unheld_wall"] = "no target found on it"
                result.wall = None
        add_times(result.times_ms, times)
        return result

    def _on_alternatives(self, gray, wall, result: SenseResult, times) -> SenseResult:
        """Nothing on the best wall, nothing the unbound search's candidates voted for:
        the target searched on the wall detector's other hypotheses (best first, at
        most ``hierarchy.alternatives_last``, each at least ``hierarchy.min_alternative_confidence``
        and not the best wall again; past the first ``hierarchy.max_alternatives``, which the
        search on the best wall tried already).  The first that holds the target is the result
        (``counts["fallback"] = "wall alternative"``); else ``result`` with what they
        rejected and their time.

        Where the wall detector bound no wall because none was clearly a wall (a falsy
        ``wall`` that carries its hypotheses), they are all searched the same way, the
        best first (hypothesis 0): walls as hypotheses the target votes for (issue 16),
        not a best one taken as fact."""
        hp = self.hierarchy
        tried = 0
        bound = bool(wall)
        if bound and not float(getattr(wall, "confidence", 1.0)) < hp.max_best_confidence:
            return result                    # the best wall is clearly best
        # those the wall loop tried already (the first max_alternatives) are not
        # searched again; k stays the hypothesis' own number (1: the first alternative)
        alternatives = list(getattr(wall, "alternatives", ()))
        first = hp.max_alternatives if bound else 0
        for k, h in enumerate(alternatives[first:], start=first + int(bound)):
            if tried >= hp.alternatives_last:
                break
            if not float(getattr(h, "confidence", 0.0)) >= hp.min_alternative_confidence:
                continue
            if bound:
                d_off, y_off = plane_offsets(self.camera_in_base, wall.pose, h.pose)
                if abs(d_off) < hp.min_alternative_offset_m and y_off < 1.0:
                    continue     # the best wall again, or its baseboard's top edge
            tried += 1
            # a hypothesis carries its candidate line's pose (1-2 cm, 0.5 degrees)
            h = WallResult(pose=h.pose, score=float(getattr(h, "quality", 0.0)),
                           reason=f"{h.reason} (wall hypothesis {k})",
                           confidence=float(h.confidence), distance=float(h.distance),
                           distance_sigma=0.02, yaw_sigma=float(np.radians(0.5)),
                           details={"from": "alternative", "hypothesis": k})
            found, on_line = self._search_on_wall(gray, h, times)
            found.counts["backprojections_on_wall"] = \
                result.counts.get("backprojections_on_wall", 0) + n_primed(on_line)
            if not bound and hp.min_unbound_hypothesis_score is not None:
                # a wall no one bound holds a target only on the target's own strong
                # evidence
                bar = hp.min_unbound_hypothesis_score
                found.reject({d: f"on_wall: score {d.score:.2f} < {bar} on a wall "
                                 "hypothesis none of which was clearly a wall"
                              for d in found.detections if not d.score >= bar})
            if hp.max_alternative_along_m is not None:
                # seen edge on, the hypothesis' distance error moves the plate along
                # the wall by that error times tan(view): at 85 degrees 11 times
                far = {}
                for d in found.detections:
                    view = view_angle(self.camera_in_base, d.pose_base)
                    along = h.distance_sigma * math.tan(math.radians(min(view, 89.9)))
                    if along > hp.max_alternative_along_m:
                        far[d] = (f"on_wall: seen {view:.0f} deg from the normal of a "
                                  f"wall hypothesis, its distance sigma "
                                  f"{h.distance_sigma * 100:.0f} cm puts the plate "
                                  f"{along * 100:.0f} cm along the wall > "
                                  f"{hp.max_alternative_along_m * 100:.0f} cm")
                if far:
                    found.reject(far)
            if found.detections:
                found.wall, found.parent = h, "wall"
                found.counts["wall_hypothesis"] = k
                found.counts["fallback"] = "wall alternative"
                found.counts["backprojections"] = int(result.counts.get("backprojections", 0))
                found.rejected = list(result.rejected) + list(found.rejected)
                add_times(found.times_ms, result.times_ms)
                recount(found)
                self.line_detector = on_line
                return found
            result.rejected = list(result.rejected) + list(found.rejected)
            result.counts["backprojections_on_wall"] = found.counts["backprojections_on_wall"]
            add_times(result.times_ms, found.times_ms)
        recount(result)
        return result


def _with_details(wall, **items):
    """A shallow copy of ``wall`` whose ``details`` are its own with ``items`` added
    (``wall`` itself unchanged: one wall object serves every target of a search)."""
    details = dict(wall.details, **items)
    if is_dataclass(wall):
        return replace(wall, details=details)
    out = copy.copy(wall)
    object.__setattr__(out, "details", details)
    return out


def _wall_entry(camera_in_base: Pose, w, held: int | None = None) -> dict:
    """A wall hypothesis in the record: its distance from the camera, yaw, confidence,
    where it came from and (searched) how many targets it held."""
    c = np.asarray(camera_in_base.xyz[:2], float)
    n = w.pose.rotation.as_matrix()[:2, 0]
    out = {"distance_m": round(abs(float(n @ (c - np.asarray(w.pose.xyz[:2], float)))), 4),
           "yaw_deg": round(float(np.degrees(w.pose.euler[0])), 2),
           "confidence": round(float(getattr(w, "confidence", float("nan"))), 3)}
    src = (getattr(w, "details", None) or {}).get("from")
    if src:
        out["from"] = str(src)
    if held is not None:
        out["held"] = int(held)
    return out


def _inner_seen(s, n) -> bool:
    """Whether :func:`inner_features_seen`'s (required, seen) ``s`` has at least ``n``
    key features seen (all of them when fewer are required); False when none are
    measurable (None, or 0 required) or ``n`` is 0 / None."""
    return bool(n) and s is not None and s[0] > 0 and s[1] >= min(s[0], n)


def _joint_evidence(result: SenseResult, minimum: float, conf: float) -> None:
    """Reject (in place) detections on a wall of confidence ``conf`` whose score times
    it is below ``minimum``, with the product in the reason."""
    result.reject({d: f"joint evidence: score {d.score:.2f} x wall confidence {conf:.2f} "
                      f"= {d.score * conf:.3f} < {minimum}"
                   for d in result.detections
                   if not d.score * conf >= minimum})           # NaN fails too


def _edges_end_at_corners(gray, result: SenseResult, max_continuing: int,
                          min_support: float = 0.8, reject: bool = True) -> dict:
    """Reject (in place; with ``reject`` False only return them) detections with more
    than ``max_continuing`` outline edges that continue past their corners (see
    :func:`bpcsp.features.edge_extensions`): {detection: reason}."""
    if not result.detections:
        return {}
    sup = edge_extensions(gray, np.stack([np.asarray(d.corners_px, float)
                                          for d in result.detections]))
    n_cont = (sup >= min_support).sum(1)
    why = {d: f"outline: {k} of {sup.shape[1]} edges continue past its corners "
              "(a longer structure's: a leg, a casing, a box)"
           for d, k in zip(result.detections, n_cont) if k > max_continuing}
    if reject:
        result.reject(why)
    return why






def _sense_top_down(gray, on_line: "Detector", first, *, min_support: float = 0.8,
                    keep: int = 3):
    """Sense on a bound wall's line from edges measured top-down (thesis chapter 7).

    Bottom-up, an edge exists only if Canny with fixed thresholds reported it; a white
    cover seen edge-on is a sliver 2-4 px wide that it often misses.  Here every
    back-projection of the line predicts its outline; the gradient is measured across
    each predicted edge (:func:`bpcsp.features.sense_edges`, one remap, the frame's
    noise model), and the ``keep`` back-projections with the best supported outline
    (at least ``min_support``) give image features: each edge's measured line, clipped
    to its predicted extent.  sense() then runs on those features as on any others
    (fits, wave 2, the pose on the line, refinement, the same verdicts).  Returns
    ``first`` when nothing is supported.  ``min_support`` 0.8: at 0.5 the quick protocol
    set gained one more true positive (53 against 52 of 60) and 24 room images one more
    false positive (on a box edge bound as the wall).
    """
    primed = on_line.primed
    if primed is None or not len(primed):
        return first
    uv = primed.uv
    p1, p2, owner, _ = segments_from_projection(uv, primed.model.edges)
    if not len(p1):
        return first
    margin = 8.0
    lo = np.nanmin(uv.reshape(-1, 2), 0) - margin
    hi = np.nanmax(uv.reshape(-1, 2), 0) + margin
    grad = FrameGradient.from_gray(gray, roi=(lo[0], lo[1], hi[0], hi[1]))
    centre = uv.mean(1)[owner]
    res = sense_edges(grad, p1, p2, owner=owner, choose_sign=True,
                      polarity=polarity_towards(p1, p2, centre, 1))
    support = np.nan_to_num(np.asarray(res.outline_support, float), nan=0.0)
    best = np.argsort(-support)[:keep]
    best = best[support[best] >= min_support]
    if not len(best):
        return first
    c, d, n = res.edge_lines()
    sel = np.isin(owner, best) & np.all(np.isfinite(c), 1)
    if not sel.any():
        return first
    # each measured line between the feet of its predicted end points
    q1 = c[sel] + np.sum((p1[sel] - c[sel]) * d[sel], 1)[:, None] * d[sel]
    q2 = c[sel] + np.sum((p2[sel] - c[sel]) * d[sel], 1)[:, None] * d[sel]
    imf = OrientedEdges(q1, q2, np.arange(int(sel.sum())), float(primed.camera.width))
    out = sense(gray, primed, params=on_line.params, validator=on_line.validator,
                entity=on_line.target.entity, image_features=imf)
    out.counts["top_down"] = int(sel.sum())
    add_times(out.times_ms, first.times_ms)     # the bottom-up attempt's time counts
    return out
