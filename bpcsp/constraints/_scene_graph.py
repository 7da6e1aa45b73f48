"""SceneGraph: entity instances and relation edges (networkx), bound or unbound.

The graph, the values (bound poses) and the solver (PoseSpace) are separate, as in
GTSAM: a relation edge comes from the ontology; binding an entity gives it a value;
``pose_space(target)`` derives the target's constrained pose space from both.
"""

from __future__ import annotations

import networkx as nx
import numpy as np

from ..errors import InputError
from ..geometry import Camera, Pose
from ._ontology import Ontology
from ._pose_space import PoseSpace, build_pose_space

__all__ = ["SceneGraph"]


class SceneGraph:
    """Instances of an ontology's entities for one camera view.

    The floor is bound from the start (base_link's z = 0 plane, known from the
    robot).  ``bind("wall", pose)`` after a wall detection; binding an object that is
    ``on`` a wall binds the wall it implies (its plane and orientation).

    Parameters
    ----------
    ontology : Ontology
    camera : Camera
    camera_in_base : Pose
        Pose of camera_optical_frame in base_link.
    """

    def __init__(self, ontology: Ontology, camera: Camera, camera_in_base: Pose, *,
                 far: float = 5.0):
        self.ontology = ontology
        self.camera = camera
        self.camera_in_base = camera_in_base
        self.far = far
        self.graph = nx.MultiDiGraph()
        for name, kind in ontology.entities.items():
            self.graph.add_node(name, kind=kind.kind, pose=None, implied=False)
        for name, kind in ontology.entities.items():
            for rel in kind.relations:
                if rel.other != "camera":
                    self.graph.add_edge(name, rel.other, key=rel.name, relation=rel)
        self.graph.nodes["floor"]["pose"] = Pose.identity() if "floor" in self.graph else None

    # values -------------------------------------------------------------------
    def _check(self, entity: str) -> None:
        if entity not in self.graph:
            raise InputError(f"unknown entity {entity!r}; entities: "
                             f"{', '.join(sorted(self.graph.nodes))}", field="entity")

    def bind(self, entity: str, pose) -> None:
        """Bind ``entity`` to a pose in base_link (a Pose or a Detection)."""
        self._check(entity)
        pose = getattr(pose, "pose_base", pose)
        if not isinstance(pose, Pose):
            raise InputError(f"expected a Pose or a Detection, got {type(pose).__name__}",
                             field="pose")
        self.graph.nodes[entity]["pose"] = pose
        self.graph.nodes[entity]["implied"] = False
        kind = self.ontology[entity]
        on = kind.relation("on")
        if on is not None and on.other in self.graph and self.bound(on.other) is None:
            # an object in a wall gives the wall: same orientation, its plane behind the
            # object's front face, origin at floor height
            thickness = kind.model().thickness if kind.model_name else 0.0
            r = pose.rotation.as_matrix()
            origin = pose.xyz - r[:, 0] * thickness
            origin = np.array([origin[0], origin[1], 0.0])
            yaw = float(pose.euler[0])
            self.graph.nodes[on.other]["pose"] = Pose.from_euler(origin, yaw=yaw)
            self.graph.nodes[on.other]["implied"] = True

    def unbind(self, entity: str) -> None:
        self._check(entity)
        if entity == "floor":
            raise InputError("the floor is known from the robot and cannot be unbound",
                             field="entity")
        self.graph.nodes[entity]["pose"] = None
        for other in self.graph.nodes:
            if self.graph.nodes[other].get("implied"):
                still = any(self.graph.nodes[n]["pose"] is not None and
                            self.graph.has_edge(n, other, key="on")
                            for n in self.graph.predecessors(other))
                if not still:
                    self.graph.nodes[other]["pose"] = None
                    self.graph.nodes[other]["implied"] = False

    def bound(self, entity: str) -> Pose | None:
        self._check(entity)
        return self.graph.nodes[entity]["pose"]

    def is_implied(self, entity: str) -> bool:
        return bool(self.graph.nodes[entity].get("implied"))

    def relations(self, entity: str) -> list:
        self._check(entity)
        return list(self.ontology[entity].relations)

    # solving ----------------------------------------------------------------------
    def pose_space(self, target: str, **kwargs) -> PoseSpace:
        """The live pose space of ``target`` (see :class:`PoseSpace`)."""
        self._check(target)
        kind = self.ontology[target]
        model = kind.model()
        on = kind.relation("on")
        wall = self.bound(on.other) if on is not None else None
        kwargs.setdefault("far", self.far)
        return build_pose_space(target, model, kind.relations, self.camera,
                                self.camera_in_base, wall=wall, **kwargs)

    def __repr__(self):
        b = [n for n in self.graph.nodes if self.graph.nodes[n]["pose"] is not None]
        return f"SceneGraph({len(self.graph)} entities, bound: {', '.join(b)})"
