"""A tf-like tree of named frames, and a robot's kinematic tree from URDF.

``FrameTree.lookup(target, source)`` follows tf2's ``lookup_transform(target, source)``:
it returns the pose of ``source`` in ``target``, the transform that maps source
coordinates into target coordinates.

References: thesis sections 3.1-3.2.
"""

from __future__ import annotations

from pathlib import Path

import networkx as nx
import numpy as np

from ..errors import FrameLookupError, InputError
from ._pose import Pose

__all__ = ["FrameTree", "CAMERA_OPTICAL_IN_LINK", "ROBOT_URDF"]

#: Pose of ``camera_optical_frame`` (X right, Y down, Z forward) in ``camera_link``
#: (X forward, Y left, Z up): REP 103's rpy (-pi/2, 0, -pi/2).
CAMERA_OPTICAL_IN_LINK = Pose.from_euler(yaw=-np.pi / 2, pitch=0.0, roll=-np.pi / 2)

#: bpcsp's URDF of the thesis robot (Mongo): zero joints put the camera 0.5 m above
#: the floor, tilted 15 degrees down.
ROBOT_URDF = Path(__file__).resolve().parent.parent / "data" / "thesis_robot.urdf"


class FrameTree:
    """Named frames joined by static or updatable transforms.

    Each edge stores the pose of a child frame in its parent frame.  A frame has at
    most one parent (it is a tree, as in tf).

    Examples
    --------
    >>> tree = FrameTree()
    >>> tree.set_transform("base_link", "camera_link", Pose([0, 0, 0.5]))
    >>> tree.lookup("base_link", "camera_link").xyz
    array([0. , 0. , 0.5])
    """

    def __init__(self):
        self._graph = nx.DiGraph()
        self._joints: dict[str, dict] = {}

    # building -----------------------------------------------------------------
    def set_transform(self, parent: str, child: str, child_in_parent: Pose, *,
                      static: bool = True) -> None:
        """Add or update the edge ``parent -> child`` with the pose of child in parent."""
        if not isinstance(child_in_parent, Pose):
            raise InputError(f"expected a Pose, got {type(child_in_parent).__name__}",
                             field="child_in_parent")
        if parent == child:
            raise InputError(f"a frame cannot be its own parent ({parent!r})", field="parent")
        existing = list(self._graph.predecessors(child)) if child in self._graph else []
        if existing and existing[0] != parent:
            raise InputError(
                f"frame {child!r} already has parent {existing[0]!r}; cannot also be "
                f"a child of {parent!r}", field="child")
        self._graph.add_edge(parent, child, pose=child_in_parent, static=static)
        if not nx.is_directed_acyclic_graph(self._graph):
            self._graph.remove_edge(parent, child)
            raise InputError(f"{parent!r} -> {child!r} would close a cycle", field="child")

    @property
    def frames(self) -> list[str]:
        return sorted(self._graph.nodes)

    def parent(self, frame: str) -> str | None:
        self._check_known(frame)
        preds = list(self._graph.predecessors(frame))
        return preds[0] if preds else None

    def _check_known(self, frame: str) -> None:
        if frame not in self._graph:
            raise FrameLookupError(
                f"unknown frame {frame!r}; known frames: {', '.join(self.frames) or 'none'}")

    def _to_root(self, frame: str) -> tuple[list[str], Pose]:
        """Path from ``frame`` up to its root and the pose of ``frame`` in the root."""
        path = [frame]
        pose = Pose.identity()
        node = frame
        while True:
            preds = list(self._graph.predecessors(node))
            if not preds:
                return path, pose
            parent = preds[0]
            pose = self._graph.edges[parent, node]["pose"].compose(pose)
            path.append(parent)
            node = parent

    def lookup(self, target: str, source: str) -> Pose:
        """Pose of ``source`` in ``target`` (maps source coordinates into target).

        Raises
        ------
        FrameLookupError
            If a frame is unknown or the two frames are in different trees.
        """
        self._check_known(target)
        self._check_known(source)
        src_path, source_in_root = self._to_root(source)
        tgt_path, target_in_root = self._to_root(target)
        if src_path[-1] != tgt_path[-1]:
            raise FrameLookupError(
                f"frames {target!r} and {source!r} are not connected "
                f"(roots {tgt_path[-1]!r} and {src_path[-1]!r})")
        return target_in_root.inverse().compose(source_in_root)

    # URDF ---------------------------------------------------------------------
    @classmethod
    def from_urdf(cls, path: str | Path = ROBOT_URDF, joints: dict[str, float] | None = None
                  ) -> "FrameTree":
        """Load a robot's kinematic tree from a URDF file.

        Joint positions (metres for prismatic, radians for revolute joints) default to 0
        and are clipped to their URDF limits; :meth:`set_joint` updates them.
        pytransform3d parses the URDF and computes each joint's transform.
        """
        from pytransform3d.urdf import UrdfTransformManager

        from .._files import read_text

        path = Path(path)
        text = read_text(path, "urdf", what="URDF")   # a regular file of at most 10 MB
        if "<!DOCTYPE" in text or "<!ENTITY" in text:
            # no DTDs: entity expansion ("billion laughs") and external entities
            raise InputError("not a valid URDF: a DOCTYPE / ENTITY declaration is not "
                             "allowed", source=str(path))
        utm = UrdfTransformManager(check=False)
        try:
            utm.load_urdf(text)
        except Exception as exc:  # pytransform3d raises its own UrdfException
            raise InputError(f"not a valid URDF: {exc}", source=str(path)) from exc
        tree = cls()
        tree._utm = utm
        # joint name -> (child, parent)
        parents: dict[str, str] = {}
        for name, (child, parent, _c2p, axis, limits, joint_type) in utm._joints.items():
            if child in parents:
                raise InputError(f"not a valid URDF: link {child!r} is the child of two "
                                 f"joints (parents {parents[child]!r} and {parent!r})",
                                 source=str(path), field=f"joint {name}")
            parents[child] = parent
            if joint_type != "fixed" and not (np.all(np.isfinite(axis))
                                              and np.linalg.norm(axis) > 1e-9):
                raise InputError(f"not a valid URDF: joint {name!r} has no axis direction "
                                 f"({np.asarray(axis).tolist()})", source=str(path),
                                 field=f"joint {name}")
            tree._joints[name] = {"child": child, "parent": parent, "type": joint_type,
                                  "limits": limits}
        for link in parents:                 # a loop of joints has no root
            seen, node = {link}, link
            while node in parents:
                node = parents[node]
                if node in seen:
                    raise InputError(f"not a valid URDF: the joints form a loop through "
                                     f"link {node!r}", source=str(path))
                seen.add(node)
        tree._joint_values = {name: 0.0 for name in tree._joints}
        try:
            for name, value in (joints or {}).items():
                tree.set_joint(name, value)
            tree._refresh_urdf()
        except InputError as exc:            # a NaN origin: name the file
            raise InputError(str(exc), source=str(path)) from exc
        return tree

    @property
    def joint_names(self) -> list[str]:
        return sorted(self._joints)

    def set_joint(self, name: str, value: float) -> None:
        """Set one URDF joint position and update the transforms below it."""
        if name not in self._joints:
            raise InputError(f"unknown joint {name!r}; joints: {', '.join(self.joint_names)}",
                             field="joint")
        value = float(value)
        if not np.isfinite(value):
            raise InputError(f"joint {name!r} value must be finite", field="joint")
        if self._joints[name]["type"] == "fixed":
            raise InputError(f"joint {name!r} is fixed and has no position", field="joint")
        lower, upper = self._joints[name]["limits"]
        value = min(max(value, lower), upper)  # as pytransform3d clips it
        self._utm.set_joint(name, value)
        self._joint_values[name] = value
        self._refresh_urdf()

    def _refresh_urdf(self) -> None:
        for name, j in self._joints.items():
            m = self._utm.get_transform(j["child"], j["parent"])  # child2parent
            self._graph.add_edge(j["parent"], j["child"],
                                 pose=Pose.from_matrix(_orthonormalise(m)),
                                 static=False, joint=name)


def _orthonormalise(m: np.ndarray) -> np.ndarray:
    u, _, vt = np.linalg.svd(m[:3, :3])
    out = np.array(m, dtype=float)
    out[:3, :3] = u @ vt
    return out
