"""Rigid transforms: one :class:`Pose` and its batch twin :class:`PoseArray`.

A pose named ``a2b`` (or "the pose of frame a in frame b") maps coordinates expressed
in frame ``a`` into frame ``b``: ``p_b = R @ p_a + t``.  Quaternions are (x, y, z, w)
as in ROS and scipy.  Euler angles are intrinsic Z-Y-X (yaw, pitch, roll), i.e.
``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)``.  ``scipy.spatial.transform.Rotation`` does
every conversion.

References: thesis section 3.1.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Iterator

import numpy as np
from scipy.spatial.transform import Rotation

from ..errors import InputError

__all__ = ["Pose", "PoseArray", "check_points", "check_quaternion"]

#: Allowed deviation of a quaternion's norm from 1 before it is rejected.
QUATERNION_NORM_TOLERANCE = 1e-3


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=np.float64, copy=True)
    a.setflags(write=False)
    return a


def check_points(points, name: str = "points", *, ndim_last: int = 3) -> np.ndarray:
    """Return ``points`` as a float64 ``(..., ndim_last)`` array or raise naming ``name``."""
    try:
        a = np.array(points, dtype=np.float64, copy=True)
    except (TypeError, ValueError) as exc:
        raise InputError(f"expected numbers, got {points!r:.60}", field=name) from exc
    if a.ndim == 0 or a.shape[-1] != ndim_last:
        raise InputError(f"expected shape (..., {ndim_last}), got {a.shape}", field=name)
    if not np.all(np.isfinite(a)):
        raise InputError("contains NaN or infinity", field=name)
    return a


def check_quaternion(quat, name: str = "quat_xyzw") -> np.ndarray:
    """Return unit quaternions ``(..., 4)`` (x, y, z, w); reject zero or non-unit ones."""
    q = check_points(quat, name, ndim_last=4)
    norm = np.linalg.norm(q, axis=-1)
    bad = np.abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE
    if np.any(bad):
        worst = float(np.atleast_1d(norm)[np.atleast_1d(bad)][0])
        raise InputError(
            f"expected a unit quaternion (x, y, z, w), got one of norm {worst:.6g}",
            field=name,
        )
    # leave already-unit quaternions bit-identical, so that Pose(p.xyz, p.quat_xyzw) == p
    scale = np.where(np.abs(norm - 1.0) <= 1e-12, 1.0, norm)
    return q / scale[..., None]


@dataclass(frozen=True, eq=False)
class Pose:
    """One rigid transform, an immutable value.

    Parameters
    ----------
    xyz : (3,) array_like
        Translation in metres.
    quat_xyzw : (4,) array_like
        Unit quaternion (x, y, z, w).  A quaternion whose norm differs from 1 by more
        than ``QUATERNION_NORM_TOLERANCE`` raises :class:`~bpcsp.errors.InputError`.

    Examples
    --------
    >>> p = Pose.from_euler([1, 0, 0], yaw=np.pi / 2)
    >>> np.round(p.apply([1, 0, 0]), 6)
    array([1., 1., 0.])
    """

    xyz: np.ndarray
    quat_xyzw: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 0.0, 1.0]))

    def __post_init__(self):
        xyz = check_points(self.xyz, "xyz")
        if xyz.shape != (3,):
            raise InputError(f"expected shape (3,), got {xyz.shape}", field="xyz")
        q = check_quaternion(self.quat_xyzw)
        if q.shape != (4,):
            raise InputError(f"expected shape (4,), got {q.shape}", field="quat_xyzw")
        object.__setattr__(self, "xyz", _readonly(xyz))
        object.__setattr__(self, "quat_xyzw", _readonly(q))

    @classmethod
    def _trusted(cls, xyz: np.ndarray, quat: np.ndarray) -> "Pose":
        """A Pose of values that are already checked (an element of a PoseArray):
        no validation, only read-only copies."""
        p = object.__new__(cls)
        object.__setattr__(p, "xyz", _readonly(xyz))
        object.__setattr__(p, "quat_xyzw", _readonly(quat))
        return p

    # construction -------------------------------------------------------------
    @classmethod
    def identity(cls) -> "Pose":
        return cls(np.zeros(3))

    @classmethod
    def from_rotation(cls, xyz, rotation: Rotation) -> "Pose":
        return cls(xyz, rotation.as_quat())

    @classmethod
    def from_matrix(cls, matrix) -> "Pose":
        """From a 4x4 homogeneous matrix (the rotation block must be orthonormal)."""
        m = check_points(matrix, "matrix", ndim_last=4)
        if m.shape != (4, 4):
            raise InputError(f"expected shape (4, 4), got {m.shape}", field="matrix")
        r = m[:3, :3]
        if not np.allclose(r @ r.T, np.eye(3), atol=1e-6) or np.linalg.det(r) < 0:
            raise InputError("rotation block is not a proper rotation", field="matrix")
        return cls(m[:3, 3], Rotation.from_matrix(r).as_quat())

    @classmethod
    def from_euler(cls, xyz=(0.0, 0.0, 0.0), yaw: float = 0.0, pitch: float = 0.0,
                   roll: float = 0.0) -> "Pose":
        """From translation and intrinsic Z-Y-X Euler angles in radians."""
        return cls(xyz, Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_quat())

    @classmethod
    def from_rvec_tvec(cls, rvec, tvec) -> "Pose":
        """From OpenCV's axis-angle ``rvec`` and ``tvec`` (object in camera frame)."""
        rvec = check_points(np.reshape(rvec, -1), "rvec")
        tvec = check_points(np.reshape(tvec, -1), "tvec")
        return cls(tvec, Rotation.from_rotvec(rvec).as_quat())

    # views --------------------------------------------------------------------
    @cached_property
    def rotation(self) -> Rotation:
        # a Pose is immutable: its Rotation is built once (scipy objects cost ~10 us)
        return Rotation.from_quat(self.quat_xyzw)

    @property
    def matrix(self) -> np.ndarray:
        """(4, 4) homogeneous matrix."""
        m = np.eye(4)
        m[:3, :3] = self.rotation.as_matrix()
        m[:3, 3] = self.xyz
        return m

    @property
    def euler(self) -> np.ndarray:
        """(yaw, pitch, roll) in radians, intrinsic Z-Y-X."""
        return self.rotation.as_euler("ZYX")

    @property
    def rpy(self) -> np.ndarray:
        """(roll, pitch, yaw) in radians, the order ROS messages print."""
        return self.euler[::-1].copy()

    @property
    def rvec(self) -> np.ndarray:
        return self.rotation.as_rotvec()

    @property
    def tvec(self) -> np.ndarray:
        return np.array(self.xyz)

    # algebra ------------------------------------------------------------------
    def compose(self, other: "Pose | PoseArray") -> "Pose | PoseArray":
        """``self ∘ other``: if other is a2b and self is b2c, the result is a2c."""
        if isinstance(other, PoseArray):
            return PoseArray.from_pose(self, len(other)).compose(other)
        r = self.rotation
        return Pose._trusted(self.xyz + r.apply(np.array(other.xyz)),
                             (r * other.rotation).as_quat())

    __matmul__ = compose

    def inverse(self) -> "Pose":
        inv = self.__dict__.get("_inverse")        # immutable: computed once
        if inv is None:
            r_inv = self.rotation.inv()
            inv = Pose._trusted(-r_inv.apply(np.array(self.xyz)), r_inv.as_quat())
            self.__dict__["_inverse"] = inv
        return inv

    def between(self, other: "Pose") -> "Pose":
        """The pose of ``other`` expressed in ``self``'s frame: ``self⁻¹ ∘ other``."""
        return self.inverse().compose(other)

    def apply(self, points) -> np.ndarray:
        """Map ``(..., 3)`` points from the source frame into the target frame."""
        p = check_points(points)
        return p @ self.rotation.as_matrix().T + self.xyz

    def angle_to(self, other: "Pose") -> float:
        """Geodesic rotation angle between the two orientations, radians."""
        return float((self.rotation.inv() * other.rotation).magnitude())

    def distance_to(self, other: "Pose") -> float:
        return float(np.linalg.norm(self.xyz - other.xyz))

    def __eq__(self, other) -> bool:
        if not isinstance(other, Pose):
            return NotImplemented
        return bool(np.array_equal(self.xyz, other.xyz)
                    and np.array_equal(self.quat_xyzw, other.quat_xyzw))

    def __hash__(self) -> int:
        return hash((self.xyz.tobytes(), self.quat_xyzw.tobytes()))

    def allclose(self, other: "Pose", *, atol: float = 1e-9) -> bool:
        """Same transform within ``atol`` (metres and radians); q and -q are equal."""
        return self.distance_to(other) <= atol and self.angle_to(other) <= atol

    def to_dict(self) -> dict:
        return {"xyz": [float(v) for v in self.xyz],
                "quat_xyzw": [float(v) for v in self.quat_xyzw]}

    def __repr__(self) -> str:
        y, p, r = np.degrees(self.euler)
        x = ", ".join(f"{v:.4f}" for v in self.xyz)
        return f"Pose(xyz=[{x}], yaw={y:.2f}°, pitch={p:.2f}°, roll={r:.2f}°)"


class PoseArray:
    """N rigid transforms at once, vectorised (struct of arrays).

    Parameters
    ----------
    xyz : (N, 3) array_like
        Translations in metres.
    quat_xyzw : (N, 4) array_like
        Unit quaternions (x, y, z, w).

    Notes
    -----
    Every operation of :class:`Pose` exists here for ``N`` poses; ``batch[i]`` is the
    i-th :class:`Pose`, and ``batch[mask]`` / ``batch[idx]`` a sub-batch.  The stored
    arrays are copies and read-only.
    """

    __slots__ = ("_xyz", "_quat", "_rot")

    def __init__(self, xyz, quat_xyzw):
        xyz = check_points(xyz, "xyz")
        q = check_quaternion(quat_xyzw)
        xyz = xyz.reshape(-1, 3)
        q = q.reshape(-1, 4)
        if len(xyz) != len(q):
            raise InputError(f"{len(xyz)} translations but {len(q)} quaternions",
                             field="PoseArray")
        self._xyz = _readonly(xyz)
        self._quat = _readonly(q)
        self._rot = None

    @classmethod
    def _trusted(cls, xyz: np.ndarray, quat: np.ndarray) -> "PoseArray":
        """A PoseArray of (N, 3) and (N, 4) values that are already checked."""
        p = object.__new__(cls)
        p._xyz, p._quat, p._rot = _readonly(xyz), _readonly(quat), None
        return p

    # construction -------------------------------------------------------------
    @classmethod
    def empty(cls) -> "PoseArray":
        return cls(np.zeros((0, 3)), np.zeros((0, 4)))

    @classmethod
    def from_poses(cls, poses) -> "PoseArray":
        poses = list(poses)
        if not poses:
            return cls.empty()
        return cls(np.array([p.xyz for p in poses]), np.array([p.quat_xyzw for p in poses]))

    @classmethod
    def from_pose(cls, pose: Pose, n: int) -> "PoseArray":
        return cls(np.tile(pose.xyz, (n, 1)), np.tile(pose.quat_xyzw, (n, 1)))

    @classmethod
    def from_rotation(cls, xyz, rotation: Rotation) -> "PoseArray":
        q = rotation.as_quat().reshape(-1, 4)
        return cls(xyz, q)

    @classmethod
    def from_matrices(cls, matrices) -> "PoseArray":
        m = check_points(matrices, "matrices", ndim_last=4).reshape(-1, 4, 4)
        return cls(m[:, :3, 3], Rotation.from_matrix(m[:, :3, :3]).as_quat().reshape(-1, 4))

    @classmethod
    def from_euler(cls, xyz, yaw, pitch=0.0, roll=0.0) -> "PoseArray":
        """From ``(N, 3)`` translations and ``(N,)`` (or scalar) intrinsic Z-Y-X angles."""
        xyz = check_points(xyz, "xyz").reshape(-1, 3)
        n = len(xyz)
        ypr = np.stack(np.broadcast_arrays(
            np.asarray(yaw, float), np.asarray(pitch, float), np.asarray(roll, float)), -1)
        ypr = np.broadcast_to(ypr.reshape(-1, 3), (n, 3))
        if n == 0:
            return cls.empty()
        if not np.any(ypr[:, 1:]):
            # yaw only (upright poses, the common case): the quaternion directly
            half = 0.5 * ypr[:, 0]
            q = np.zeros((n, 4))
            q[:, 2], q[:, 3] = np.sin(half), np.cos(half)
            return cls(xyz, q)
        return cls(xyz, Rotation.from_euler("ZYX", ypr).as_quat().reshape(-1, 4))

    @classmethod
    def from_rvecs_tvecs(cls, rvecs, tvecs) -> "PoseArray":
        rvecs = check_points(rvecs, "rvecs").reshape(-1, 3)
        return cls(tvecs, Rotation.from_rotvec(rvecs).as_quat().reshape(-1, 4))

    # views --------------------------------------------------------------------
    def __len__(self) -> int:
        return len(self._xyz)

    @property
    def xyz(self) -> np.ndarray:
        return self._xyz

    @property
    def quat_xyzw(self) -> np.ndarray:
        return self._quat

    @property
    def rotations(self) -> Rotation:
        if self._rot is None:
            self._rot = Rotation.from_quat(self._quat) if len(self) else None
        return self._rot

    @property
    def rotation_matrices(self) -> np.ndarray:
        if len(self) == 0:
            return np.zeros((0, 3, 3))
        return self.rotations.as_matrix().reshape(-1, 3, 3)

    @property
    def matrices(self) -> np.ndarray:
        m = np.tile(np.eye(4), (len(self), 1, 1))
        m[:, :3, :3] = self.rotation_matrices
        m[:, :3, 3] = self._xyz
        return m

    @property
    def euler(self) -> np.ndarray:
        """(N, 3) of (yaw, pitch, roll) in radians."""
        if len(self) == 0:
            return np.zeros((0, 3))
        return self.rotations.as_euler("ZYX").reshape(-1, 3)

    @property
    def rpy(self) -> np.ndarray:
        return self.euler[:, ::-1].copy()

    @property
    def rvecs(self) -> np.ndarray:
        if len(self) == 0:
            return np.zeros((0, 3))
        return self.rotations.as_rotvec().reshape(-1, 3)

    @property
    def tvecs(self) -> np.ndarray:
        return np.array(self._xyz)

    def __getitem__(self, index) -> "Pose | PoseArray":
        # elements of a checked batch need no second check
        if isinstance(index, (int, np.integer)):
            return Pose._trusted(self._xyz[index], self._quat[index])
        return PoseArray._trusted(self._xyz[index].reshape(-1, 3),
                                  self._quat[index].reshape(-1, 4))

    def __iter__(self) -> Iterator[Pose]:
        for i in range(len(self)):
            yield self[i]

    # algebra ------------------------------------------------------------------
    def compose(self, other: "Pose | PoseArray") -> "PoseArray":
        """Element-wise ``self[i] ∘ other[i]`` (a single Pose broadcasts)."""
        if len(self) == 0:
            return PoseArray.empty()
        if isinstance(other, Pose):
            t = self._xyz + self.rotations.apply(np.array(other.xyz)).reshape(-1, 3)
            q = (self.rotations * other.rotation).as_quat().reshape(-1, 4)
            return PoseArray._trusted(t, q)
        if len(other) != len(self):
            raise InputError(f"cannot compose {len(self)} poses with {len(other)}",
                             field="PoseArray.compose")
        t = self._xyz + self.rotations.apply(np.array(other.xyz)).reshape(-1, 3)
        q = (self.rotations * other.rotations).as_quat().reshape(-1, 4)
        return PoseArray._trusted(t, q)

    def __matmul__(self, other):
        return self.compose(other)

    def __rmatmul__(self, other):
        if isinstance(other, Pose):
            return other.compose(self)
        return NotImplemented

    def inverse(self) -> "PoseArray":
        if len(self) == 0:
            return PoseArray.empty()
        r_inv = self.rotations.inv()
        return PoseArray._trusted(-r_inv.apply(np.array(self._xyz)).reshape(-1, 3),
                                  r_inv.as_quat().reshape(-1, 4))

    def apply(self, points) -> np.ndarray:
        """Map model points ``(P, 3)`` through every pose: returns ``(N, P, 3)``.

        ``(N, P, 3)`` input maps each pose's own points.
        """
        p = check_points(points)
        r = self.rotation_matrices
        if p.ndim == 2:
            return np.einsum("nij,pj->npi", r, p) + self._xyz[:, None, :]
        if p.ndim == 3 and len(p) == len(self):
            return np.einsum("nij,npj->npi", r, p) + self._xyz[:, None, :]
        raise InputError(f"expected (P, 3) or ({len(self)}, P, 3), got {p.shape}",
                         field="points")

    def angles_to(self, other: "Pose | PoseArray") -> np.ndarray:
        """(N,) geodesic angles between orientations, radians."""
        if len(self) == 0:
            return np.zeros(0)
        other_r = other.rotation if isinstance(other, Pose) else other.rotations
        return (self.rotations.inv() * other_r).magnitude().reshape(-1)

    @staticmethod
    def concatenate(arrays) -> "PoseArray":
        arrays = [a for a in arrays if len(a)]
        if not arrays:
            return PoseArray.empty()
        return PoseArray(np.concatenate([a.xyz for a in arrays]),
                         np.concatenate([a.quat_xyzw for a in arrays]))

    def __repr__(self) -> str:
        return f"PoseArray(n={len(self)})"
