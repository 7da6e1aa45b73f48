"""Pose constraints as objects with vectorised residuals, and the post-validator.

A constraint knows what it relates (a target pose in ``base_link``), its expected value
and tolerance, and returns a residual over a :class:`~bpcsp.geometry.PoseArray`; a
residual whose magnitude exceeds the tolerance means the constraint is broken.
:class:`ConstraintSet.check` is the post-validator of thesis 4.3.7 / 5.6.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..engine import CheckResult
from ..geometry import PoseArray
from ..units import INCH

__all__ = ["Constraint", "Upright", "HeightAbove", "RangeLimit", "FacesCamera",
           "ConstraintSet", "CheckResult", "thesis_outlet_constraints"]


class Constraint:
    """Base class: ``residual(poses) -> (N, k)`` and the tolerance it is held to."""

    name: str = "constraint"

    def residual(self, poses: PoseArray, camera_in_base=None) -> np.ndarray:  # pragma: no cover
        raise NotImplementedError

    def violation(self, poses: PoseArray, camera_in_base=None, relax: float = 1.0
                  ) -> np.ndarray:
        """(N,) how far beyond the tolerance each pose is (<= 0: satisfied).

        ``relax`` widens value ± tolerance constraints (a pre-check before refinement).
        """
        raise NotImplementedError  # pragma: no cover

    def describe(self, value: float) -> str:
        return f"{self.name}: off by {value:.4g}"


@dataclass(frozen=True)
class Upright(Constraint):
    """Roll and pitch of the target in base_link are 0 ± ``tolerance`` (radians).

    What ``perpendicular_to(floor)`` and ``on(wall)`` imply for an object on a wall
    standing on a level floor.
    """

    tolerance: float = np.radians(5.0)
    name: str = "upright"

    def residual(self, poses, camera_in_base=None):
        rpy = poses.rpy
        return rpy[:, :2]

    def violation(self, poses, camera_in_base=None, relax=1.0):
        return np.abs(self.residual(poses)).max(1) - self.tolerance

    def describe(self, value):
        return (f"{self.name}: roll/pitch {np.degrees(value + self.tolerance):.1f}°, "
                f"expected 0 ± {np.degrees(self.tolerance):.0f}°")


@dataclass(frozen=True)
class HeightAbove(Constraint):
    """Centre height above the floor (base_link z = 0) is ``value ± tolerance`` metres."""

    value: float
    tolerance: float
    name: str = "height_above(floor)"

    def residual(self, poses, camera_in_base=None):
        return (poses.xyz[:, 2] - self.value)[:, None]

    def violation(self, poses, camera_in_base=None, relax=1.0):
        return np.abs(self.residual(poses)[:, 0]) - self.tolerance * relax

    def describe(self, value):
        return (f"{self.name}: off by {value + self.tolerance:.3f} m, expected "
                f"{self.value:.4f} ± {self.tolerance:.4f} m")


@dataclass(frozen=True)
class RangeLimit(Constraint):
    """Horizontal distance from the camera within [near, far] metres."""

    near: float = 0.3
    far: float = 6.0
    name: str = "range"

    def residual(self, poses, camera_in_base=None):
        c = np.zeros(3) if camera_in_base is None else camera_in_base.xyz
        d = np.hypot(poses.xyz[:, 0] - c[0], poses.xyz[:, 1] - c[1])
        return d[:, None]

    def violation(self, poses, camera_in_base=None, relax=1.0):
        d = self.residual(poses, camera_in_base)[:, 0]
        return np.maximum(self.near - d, d - self.far)

    def describe(self, value):
        return f"{self.name}: {value:.2f} m outside [{self.near}, {self.far}] m"


@dataclass(frozen=True)
class FacesCamera(Constraint):
    """The visible side (model +X) faces the camera: angle to the camera < ``max_angle``."""

    max_angle: float = np.radians(89.0)
    name: str = "faces(camera)"

    def residual(self, poses, camera_in_base=None):
        c = np.zeros(3) if camera_in_base is None else camera_in_base.xyz
        normal = poses.rotation_matrices[:, :, 0]
        to_cam = c[None] - poses.xyz
        to_cam[:, 2] = 0
        normal = normal.copy()
        normal[:, 2] = 0
        cosang = np.einsum("ni,ni->n", normal, to_cam) / np.maximum(
            np.linalg.norm(normal, axis=1) * np.linalg.norm(to_cam, axis=1), 1e-12)
        return np.arccos(np.clip(cosang, -1, 1))[:, None]

    def violation(self, poses, camera_in_base=None, relax=1.0):
        return self.residual(poses, camera_in_base)[:, 0] - self.max_angle

    def describe(self, value):
        return f"{self.name}: turned {np.degrees(value + self.max_angle):.0f}° away"


class ConstraintSet:
    """The live constraints on one target; ``check`` is the post-validator."""

    #: A constraint set knows no bound wall nor a height band (:class:`Validator`).
    height_tol = None

    def __init__(self, constraints, *, nominal_height: float | None = None):
        self.constraints = list(constraints)
        self.nominal_height = nominal_height

    def bound_line(self):
        """None: a constraint set alone binds no wall (:class:`~bpcsp.engine.Validator`)."""
        return None

    def check(self, poses: PoseArray, camera_in_base=None, *, relax: float = 1.0) -> CheckResult:
        """Per pose: ok, or the first broken constraint, by how much, and why."""
        n = len(poses)
        ok = np.ones(n, bool)
        failed = np.full(n, "", dtype=object)
        amount = np.zeros(n)
        describe = {c.name: c.describe for c in self.constraints}
        if n == 0:
            return CheckResult(ok, failed, amount, describe)
        for c in self.constraints:
            v = c.violation(poses, camera_in_base, relax=relax)
            newly = ok & (v > 0)
            failed[newly] = c.name
            amount[newly] = v[newly]
            ok &= ~newly
        return CheckResult(ok, failed, amount, describe)

    def __iter__(self):
        return iter(self.constraints)

    def __repr__(self):
        return f"ConstraintSet({', '.join(c.name for c in self.constraints)})"


def thesis_outlet_constraints(height: float = 12 * INCH, tolerance: float = INCH
                              ) -> ConstraintSet:
    """The thesis's post-validation (4.3.7): roll, pitch 0 ± 5°, height 11-13 in."""
    return ConstraintSet([HeightAbove(height, tolerance), Upright(np.radians(5.0)),
                          RangeLimit(), FacesCamera()], nominal_height=height)
