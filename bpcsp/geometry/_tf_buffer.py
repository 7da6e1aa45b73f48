"""A tf buffer with time: stamped and static transforms, looked up with interpolation.

``TfBuffer.lookup(target, source, stamp)`` follows tf2's
``lookupTransform(target_frame, source_frame, time)``: it returns the pose of ``source``
in ``target`` at ``stamp``, the transform that maps source coordinates into target
coordinates.  Between two samples of an edge the translation is interpolated linearly
and the rotation by slerp; at a sample's stamp the sample itself is returned.  Static
transforms (``/tf_static``) are valid at all times.  A lookup outside an edge's samples
by more than ``extrapolation_s`` raises :class:`~bpcsp.errors.FrameLookupError`
(within it, the nearest sample is held), as does an unknown frame or two frames in
different trees.

References: DESIGN.md section 9; tf2's BufferCore.
"""

from __future__ import annotations

import math
from bisect import bisect_right

import numpy as np

from ..errors import FrameLookupError, InputError
from ._pose import Pose, PoseArray

__all__ = ["TfBuffer", "slerp_quaternions"]


def slerp_quaternions(q0: np.ndarray, q1: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """Spherical interpolation of unit quaternions ``(N, 4)`` at fractions ``(N,)``.

    ``alpha == 0`` returns ``q0`` and ``alpha == 1`` returns ``q1`` (up to the sign
    chosen for the shorter arc) bit for bit; the shorter of the two arcs is taken.
    """
    q0 = np.asarray(q0, float).reshape(-1, 4)
    q1 = np.asarray(q1, float).reshape(-1, 4)
    a = np.asarray(alpha, float).reshape(-1)
    dot = np.sum(q0 * q1, axis=1)
    q1 = np.where((dot < 0)[:, None], -q1, q1)
    dot = np.abs(dot)
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    s = np.sin(theta)
    near = s < 1e-9
    with np.errstate(invalid="ignore", divide="ignore"):
        w0 = np.where(near, 1.0 - a, np.sin((1.0 - a) * theta) / np.where(near, 1.0, s))
        w1 = np.where(near, a, np.sin(a * theta) / np.where(near, 1.0, s))
    out = w0[:, None] * q0 + w1[:, None] * q1
    out /= np.linalg.norm(out, axis=1, keepdims=True)
    exact0 = a == 0.0
    out[exact0] = q0[exact0]
    return out


class _Edge:
    """Samples of one parent -> child edge, sorted by stamp."""

    __slots__ = ("parent", "static", "stamps", "xyz", "quat", "_arr")

    def __init__(self, parent: str, static: bool):
        self.parent = parent
        self.static = static
        self.stamps: list[float] = []
        self.xyz: list[np.ndarray] = []
        self.quat: list[np.ndarray] = []
        self._arr = None           # (stamps, xyz, quat) arrays, rebuilt lazily

    def insert(self, stamp: float, pose: Pose) -> None:
        if self.static:
            self.stamps, self.xyz, self.quat = [stamp], [pose.xyz], [pose.quat_xyzw]
        else:
            i = bisect_right(self.stamps, stamp)
            if i and self.stamps[i - 1] == stamp:       # same stamp: replace
                self.xyz[i - 1], self.quat[i - 1] = pose.xyz, pose.quat_xyzw
            else:
                self.stamps.insert(i, stamp)
                self.xyz.insert(i, pose.xyz)
                self.quat.insert(i, pose.quat_xyzw)
        self._arr = None

    def prune(self, oldest: float) -> None:
        if self.static or not self.stamps:
            return
        i = bisect_right(self.stamps, oldest)
        keep = max(0, min(i - 1, len(self.stamps) - 1))
        if keep:
            del self.stamps[:keep], self.xyz[:keep], self.quat[:keep]
            self._arr = None

    def arrays(self):
        if self._arr is None:
            self._arr = (np.array(self.stamps, float), np.array(self.xyz, float).reshape(-1, 3),
                         np.array(self.quat, float).reshape(-1, 4))
        return self._arr

    def at(self, child: str, stamps: np.ndarray, tolerance: float) -> tuple[np.ndarray, np.ndarray]:
        """(M, 3) translations and (M, 4) quaternions of child in parent at ``stamps``."""
        t, xyz, quat = self.arrays()
        m = len(stamps)
        if self.static or len(t) == 1:
            if not self.static:
                _check_range(self.parent, child, t, stamps, tolerance)
            return np.repeat(xyz[:1], m, 0), np.repeat(quat[:1], m, 0)
        _check_range(self.parent, child, t, stamps, tolerance)
        s = np.clip(stamps, t[0], t[-1])
        i = np.clip(np.searchsorted(t, s, side="right") - 1, 0, len(t) - 2)
        alpha = (s - t[i]) / (t[i + 1] - t[i])
        alpha = np.clip(alpha, 0.0, 1.0)
        x = xyz[i] + alpha[:, None] * (xyz[i + 1] - xyz[i])
        x[alpha == 0.0] = xyz[i][alpha == 0.0]
        end = alpha == 1.0
        x[end] = xyz[i + 1][end]
        q = slerp_quaternions(quat[i], quat[i + 1], np.where(end, 0.0, alpha))
        q[end] = quat[i + 1][end]
        return x, q


def _check_range(parent: str, child: str, t: np.ndarray, stamps: np.ndarray,
                 tolerance: float) -> None:
    lo, hi = t[0] - tolerance, t[-1] + tolerance
    bad = (stamps < lo) | (stamps > hi)
    if np.any(bad):
        s = float(stamps[np.argmax(bad)])
        side = "before the first" if s < lo else "after the last"
        raise FrameLookupError(
            f"extrapolation: lookup at t={s:.6f} s of {parent!r} -> {child!r} is "
            f"{abs(s - (t[0] if s < lo else t[-1])):.3f} s {side} sample "
            f"(samples span [{t[0]:.6f}, {t[-1]:.6f}] s, tolerance {tolerance:g} s)")


class TfBuffer:
    """Stamped and static transforms between named frames, a tree as in tf2.

    Parameters
    ----------
    cache_s : float
        Keep this many seconds of dynamic samples behind the newest one per edge
        (``math.inf``: keep everything, as a reader of a whole bag wants).
    extrapolation_s : float
        A lookup may lie this far outside an edge's samples (the nearest sample is
        held); farther raises :class:`~bpcsp.errors.FrameLookupError`.

    Examples
    --------
    >>> tf = TfBuffer()
    >>> tf.set_transform("odom", "base_link", 0.0, Pose([0.0, 0, 0]))
    >>> tf.set_transform("odom", "base_link", 1.0, Pose([1.0, 0, 0]))
    >>> tf.set_transform("base_link", "camera_link", 0.0, Pose([0, 0, 0.5]), static=True)
    >>> tf.lookup("odom", "camera_link", 0.25).xyz
    array([0.25, 0.  , 0.5 ])
    """

    def __init__(self, cache_s: float = 10.0, *, extrapolation_s: float = 0.05):
        for name, v in (("cache_s", cache_s), ("extrapolation_s", extrapolation_s)):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not v >= 0:
                raise InputError(f"expected a non-negative number of seconds, got {v!r}",
                                 field=name)
        self.cache_s = float(cache_s)
        self.extrapolation_s = float(extrapolation_s)
        self._edges: dict[str, _Edge] = {}        # child -> edge from its parent
        self._frames: set[str] = set()

    # building -----------------------------------------------------------------
    def set_transform(self, parent: str, child: str, stamp: float, pose: Pose,
                      static: bool = False) -> None:
        """Record the pose of ``child`` in ``parent`` at ``stamp`` (seconds).

        A frame has one parent; giving it another raises
        :class:`~bpcsp.errors.InputError`, as does a transform that would close a cycle.
        """
        if not isinstance(pose, Pose):
            raise InputError(f"expected a Pose, got {type(pose).__name__}", field="pose")
        if not parent or not child or not isinstance(parent, str) or not isinstance(child, str):
            raise InputError(f"expected two frame names, got {parent!r} -> {child!r}",
                             field="frame_id")
        if parent == child:
            raise InputError(f"a frame cannot be its own parent ({parent!r})", field="frame_id")
        stamp = float(stamp)
        if not math.isfinite(stamp):
            raise InputError(f"expected a finite stamp, got {stamp!r}", field="stamp")
        edge = self._edges.get(child)
        if edge is not None and edge.parent != parent:
            raise InputError(f"frame {child!r} already has parent {edge.parent!r}; cannot "
                             f"also be a child of {parent!r}", field="child_frame_id")
        if edge is None:
            node = parent                 # would the new edge close a cycle?
            while node in self._edges:
                node = self._edges[node].parent
                if node == child:
                    raise InputError(f"{parent!r} -> {child!r} would close a cycle",
                                     field="child_frame_id")
            edge = self._edges[child] = _Edge(parent, bool(static))
        elif edge.static != bool(static):
            raise InputError(f"{parent!r} -> {child!r} is already "
                             f"{'static' if edge.static else 'dynamic'}", field="static")
        edge.insert(stamp, pose)
        if not edge.static and math.isfinite(self.cache_s):
            edge.prune(edge.stamps[-1] - self.cache_s)
        self._frames.update((parent, child))

    # queries ------------------------------------------------------------------
    @property
    def frames(self) -> list[str]:
        return sorted(self._frames)

    def parent(self, frame: str) -> str | None:
        self._check_known(frame)
        edge = self._edges.get(frame)
        return edge.parent if edge else None

    def time_range(self, child: str) -> tuple[float, float] | None:
        """First and last stamp of the edge into ``child`` (None if static or a root)."""
        edge = self._edges.get(child)
        if edge is None or edge.static or not edge.stamps:
            return None
        return edge.stamps[0], edge.stamps[-1]

    def _check_known(self, frame: str) -> None:
        if frame not in self._frames:
            raise FrameLookupError(
                f"unknown frame {frame!r}; known frames: {', '.join(self.frames) or 'none'}")

    def _chain(self, frame: str) -> list[str]:
        path = [frame]
        while path[-1] in self._edges:
            path.append(self._edges[path[-1]].parent)
        return path

    def _edge_poses(self, child: str, stamps: np.ndarray, tolerance: float) -> PoseArray:
        x, q = self._edges[child].at(child, stamps, tolerance)
        return PoseArray._trusted(x, q)

    def _up(self, path: list[str], stamps: np.ndarray, tolerance: float) -> PoseArray | None:
        """Pose of ``path[0]`` in ``path[-1]`` (None when the path is one frame)."""
        pose = None
        for child in path[:-1]:
            edge_pose = self._edge_poses(child, stamps, tolerance)
            pose = edge_pose if pose is None else edge_pose.compose(pose)
        return pose

    def lookup_many(self, target: str, source: str, stamps, *,
                    tolerance_s: float | None = None) -> PoseArray:
        """Poses of ``source`` in ``target`` at each of ``stamps`` ``(M,)``, vectorised."""
        self._check_known(target)
        self._check_known(source)
        stamps = np.asarray(stamps, float).reshape(-1)
        if not np.all(np.isfinite(stamps)):
            raise InputError("stamps contain NaN or infinity", field="stamp")
        tol = self.extrapolation_s if tolerance_s is None else float(tolerance_s)
        src, tgt = self._chain(source), self._chain(target)
        if src[-1] != tgt[-1]:
            raise FrameLookupError(
                f"frames {target!r} and {source!r} are not connected: {source!r} leads to "
                f"root {src[-1]!r}, {target!r} to root {tgt[-1]!r}")
        common = next(f for f in src if f in set(tgt))
        src_up = src[:src.index(common) + 1]
        tgt_up = tgt[:tgt.index(common) + 1]
        source_in_common = self._up(src_up, stamps, tol)
        target_in_common = self._up(tgt_up, stamps, tol)
        if target_in_common is None:
            if source_in_common is None:
                return PoseArray.from_pose(Pose.identity(), len(stamps))
            return source_in_common
        inv = target_in_common.inverse()
        return inv if source_in_common is None else inv.compose(source_in_common)

    def lookup(self, target: str, source: str, stamp: float | None = None, *,
               tolerance_s: float | None = None) -> Pose:
        """Pose of ``source`` in ``target`` at ``stamp`` (seconds; maps source
        coordinates into target coordinates, tf2's argument order).

        ``stamp=None`` means the latest time every edge on the path has data for
        (tf2's time 0).

        Raises
        ------
        FrameLookupError
            An unknown frame, frames in different trees, or a stamp farther than
            ``extrapolation_s`` outside an edge's samples.
        """
        if stamp is None:
            stamp = self.latest_common_time(target, source)
        return self.lookup_many(target, source, [stamp], tolerance_s=tolerance_s)[0]

    def latest_common_time(self, target: str, source: str) -> float:
        """The newest stamp at which every dynamic edge between the frames has data
        (0.0 when the path is all static)."""
        self._check_known(target)
        self._check_known(source)
        latest = [e.stamps[-1] for f in set(self._chain(source)) ^ set(self._chain(target))
                  if (e := self._edges.get(f)) is not None and not e.static and e.stamps]
        return min(latest) if latest else 0.0

    def can_transform(self, target: str, source: str, stamp: float) -> bool:
        try:
            self.lookup(target, source, stamp)
        except FrameLookupError:
            return False
        return True

    def __repr__(self) -> str:
        n = sum(len(e.stamps) for e in self._edges.values())
        return f"TfBuffer(frames={len(self._frames)}, samples={n})"
