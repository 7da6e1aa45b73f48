"""The priming detector: one target, one camera at one pose; primes once, senses many images.

A detector binds a target (model + constraints), a camera and a camera pose.  The
batch runner (:mod:`bpcsp.search`) keeps one per distinct camera pose and target.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from .baseline import BaselineParams, detect_baseline
from ..constraints import load_ontology, thesis_outlet_constraints
from ..engine import SenseParams, prime, sense, thesis_pose_samples
from ..errors import InputError
from ..features import to_gray
from ..geometry import Camera, Pose, PoseArray
from ..model import ObjectModel
from ..units import INCH

__all__ = ["Target", "get_target", "Detector", "METHODS", "BATCH_METHODS"]

#: Detection methods.
#:  priming         back-projective priming on the ontology's pose space (the sampler)
#:  priming-thesis  the thesis taken literally: the hard-coded 110-pose disc, free
#:                  solvePnP on the fit, the fixed roll/pitch/height check after
#:                  clustering, no refinement (DESIGN.md 8)
#:  baseline        the bottom-up quadrilateral detector (thesis 5.6)
#:  priming+wall    hierarchical: detect the wall, bind it, prime the target on the
#:                  collapsed pose space (bpcsp.search); batch mode only reports the
#:                  target's detections
METHODS = ("priming", "priming-thesis", "baseline")
BATCH_METHODS = METHODS + ("priming+wall",)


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

    def __init__(self, target, camera: Camera, camera_in_base: Pose, *, method: str = "priming",
                 scene=None, samples: PoseArray | None = None, params=None, validator=None,
                 ontology=None, fraction: float = 0.5):
        if method not in METHODS:
            raise InputError(f"unknown method {method!r}; expected one of {', '.join(METHODS)}",
                             field="method")
        from ..constraints import SceneGraph

        self.ontology = ontology or load_ontology()
        self.target = get_target(target, self.ontology)
        self.camera = camera
        self.camera_in_base = camera_in_base
        self.method = method
        self.scene = scene or SceneGraph(self.ontology, camera, camera_in_base)
        self.fraction = fraction
        self.pose_space = self.scene.pose_space(self.target.entity)
        if validator is not None:
            self.validator = validator
        elif method == "priming-thesis":
            h = self.target.kind.relation("height_above") if self.target.kind else None
            self.validator = thesis_outlet_constraints(*((h.value, h.tolerance) if h else ()))
        else:
            self.validator = self.pose_space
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

    def samples(self) -> PoseArray:
        if self._samples is not None:
            return self._samples
        if self.method == "priming-thesis":
            h = self.target.kind.relation("height_above") if self.target.kind else None
            return thesis_pose_samples(self.camera_in_base,
                                       height=h.value if h else 12 * INCH)
        return self.pose_space.sample(fraction=self.fraction)

    def prime(self):
        t = time.perf_counter()
        self.primed = prime(self.target.model, self.camera, self.camera_in_base,
                            self.samples())
        self.prime_ms = (time.perf_counter() - t) * 1e3
        return self.primed

    def detect(self, image):
        """Detections in ``image`` (a :class:`~bpcsp.engine.SenseResult`).

        An empty pose space (the camera cannot see where the target may be) gives an
        empty result whose ``counts["empty_pose_space"]`` holds the reason.
        """
        gray = to_gray(image)
        if gray.shape[::-1] != (self.camera.width, self.camera.height):
            raise InputError(f"image is {gray.shape[1]}x{gray.shape[0]} but the camera file "
                             f"says {self.camera.width}x{self.camera.height}", field="image")
        if self.method == "baseline":
            return detect_baseline(gray, self.target.model, self.camera, self.camera_in_base,
                                   validator=self.validator, params=self.params,
                                   entity=self.target.entity)
        if self.primed is None:
            self.prime()
        result = sense(gray, self.primed, params=self.params, validator=self.validator,
                       entity=self.target.entity)
        if self.pose_space.empty:
            result.counts["empty_pose_space"] = self.pose_space.reason
        return result
