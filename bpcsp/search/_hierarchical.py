"""Hierarchical search: the wall first, then what lives on it (thesis 4.1, chapter 7).

``search(image, ...)`` detects the wall from the floor-wall boundary, binds it into the
SceneGraph, re-primes every other target on its collapsed pose space (a line along the
wall at the target's height, yaw fixed to the wall's) and senses.  A target whose pose
space is empty (the camera cannot see where it may be) is reported as such, not as an
error.  Without a wall the targets are searched on their unbound pose spaces; with a
wall, a target not found on it may be searched again without it (``fallback``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..constraints import SceneGraph, load_ontology
from ..detectors import Detector, detect_wall
from ..errors import InputError
from ..features import to_gray
from ..geometry import Camera, Pose
from ..io import wall_record

__all__ = ["SearchResult", "search"]


@dataclass(eq=False)
class SearchResult:
    """Per-target results of a hierarchical search.

    Attributes
    ----------
    wall : object or None
        The wall detection (:class:`bpcsp.detectors.WallResult`), falsy if none.
    results : dict
        target -> :class:`~bpcsp.engine.SenseResult`.
    pose_spaces : dict
        target -> the PoseSpace it was primed on.
    backprojections : dict
        target -> number of back-projections primed.
    times_ms : dict
    """

    wall: object
    results: dict
    pose_spaces: dict
    backprojections: dict
    scene: SceneGraph
    times_ms: dict = field(default_factory=dict)

    @property
    def detections(self) -> list:
        out = []
        for r in self.results.values():
            out.extend(r.detections)
        return out

    def to_dicts(self) -> list:
        """Detection records: the wall found (entity ``wall``, its floor line in
        ``corners_px``; ``considered``: target -> the walls its search considered),
        then the objects, with ``parent: "wall"`` for those found on it."""
        walls = [self.wall] if self.wall else []
        out = [wall_record(self.wall)] if self.wall else []
        # what each target's search considered (its own record, per target: one wall
        # serves them all)
        considered = {t: r.wall.details["considered"] for t, r in self.results.items()
                      if getattr(r, "wall", None) and
                      (getattr(r.wall, "details", None) or {}).get("considered")}
        if out and considered:
            out[0]["considered"] = considered
        for r in self.results.values():
            # a target that voted for its own wall (fallback "own-wall") reports it too,
            # once: two targets on one wall find it twice
            own = getattr(r, "wall", None)
            if own and r.detections and not any(_same_wall(own, w) for w in walls):
                walls.append(own)
                out.append(wall_record(own))
            out.extend(d.to_dict(parent=r.parent) for d in r.detections)
        return out


def _same_wall(a, b, *, distance: float = 0.02, angle_deg: float = 1.0) -> bool:
    """Whether two wall detections are one wall: the same object, or planes within
    ``distance`` (of each other's origin) and ``angle_deg``."""
    if a is b:
        return True
    na, nb = a.pose.rotation.as_matrix()[:, 0], b.pose.rotation.as_matrix()[:, 0]
    if np.degrees(np.arccos(np.clip(na @ nb, -1.0, 1.0))) > angle_deg:
        return False
    return abs(float(na @ (np.asarray(b.pose.xyz, float) - np.asarray(a.pose.xyz, float)))) \
        <= distance


def search(image, camera: Camera, camera_in_base: Pose, targets=("wall", "outlet"), *,
           ontology=None, params=None, fraction: float = 0.5, wall_params=None,
           fallback: str | bool = "own-wall") -> SearchResult:
    """Wall first, bind it, re-prime the other targets on the collapsed pose space, sense.

    One wall detection serves every target; each target is then searched by
    :class:`~bpcsp.detectors.Detector` with the hierarchical method.

    Parameters
    ----------
    image : ndarray
    camera : Camera
    camera_in_base : Pose
        Pose of camera_optical_frame in base_link.
    targets : sequence of str
        ``"wall"`` and ontology entities with models (``outlet``, ``light_switch``...);
        without ``"wall"`` the targets are searched on their unbound pose spaces.
    ontology : Ontology, optional
    params : SenseParams, optional
    fraction : float
        Sampler density (see :meth:`PoseSpace.sample`).
    fallback : {"own-wall", "no-wall", "always", "never"}
        "own-wall" (default): a target is searched on its unbound pose space when no
        wall was found or it is not on the wall found; each candidate then votes for
        its own wall and is kept only when that wall is found and the target is found
        again on its line (see :data:`bpcsp.detectors.FALLBACKS`).  "no-wall": a target
        is searched on its unbound pose space only when no wall was found.  "always" (or True): also when a wall was bound but the
        target is not found on it (the outlet may be on another wall than the one
        found); it costs the unbound search on every image without the target.
        "never" (or False): only on the wall.
    """
    onto = ontology or load_ontology()
    targets = list(targets)
    for t in targets:
        if t != "wall" and (t not in onto or onto[t].model_name is None):
            raise InputError(f"unknown target {t!r}; known targets: wall, "
                             f"{', '.join(onto.targets())}", field="targets")
    camera.check_image_size(image)
    gray = to_gray(image)
    scene = SceneGraph(onto, camera, camera_in_base)
    times, wall = {}, None
    if "wall" in targets:
        t0 = time.perf_counter()
        wall = detect_wall(image, camera, camera_in_base, params=wall_params)
        times["wall"] = (time.perf_counter() - t0) * 1e3
        if wall:
            scene.bind("wall", wall.pose)
    results, spaces, nbp = {}, {}, {}
    for t in targets:
        if t == "wall":
            continue
        t0 = time.perf_counter()
        det = Detector(t, camera, camera_in_base, params=params, ontology=onto,
                       fraction=fraction, fallback=fallback,
                       method="priming+wall" if "wall" in targets else "priming")
        if det.method == "priming+wall":
            results[t] = det.detect(gray, wall=wall)
            line = getattr(det, "line_detector", None)
            unbound = det.primed is not None
            spaces[t] = det.pose_space if unbound or line is None else line.pose_space
            nbp[t] = (len(line.primed) if line is not None else 0) + \
                (len(det.primed) if unbound else 0)
        else:
            det.prime()
            results[t] = det.detect(gray)
            spaces[t], nbp[t] = det.pose_space, len(det.primed)
        times[t] = (time.perf_counter() - t0) * 1e3
    return SearchResult(wall, results, spaces, nbp, scene, times)
