"""What sense() asks of the live constraints: the :class:`Validator` protocol.

:class:`~bpcsp.constraints.PoseSpace` implements it (and a bare
:class:`~bpcsp.constraints.ConstraintSet`); :class:`NoValidator` accepts everything.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np

__all__ = ["CheckResult", "Validator", "NoValidator", "BoundLine"]


@dataclass(frozen=True, eq=False)
class CheckResult:
    """Per-pose verdict of :meth:`ConstraintSet.check`.

    Attributes
    ----------
    ok : (N,) bool
    failed : (N,) object
        Name of the first broken constraint, '' where ok.
    amount : (N,) float
        By how much it is broken (units of that constraint).
    reasons : list of str
        Human-readable reason per pose ('' where ok); written when asked for
        (:meth:`reason` writes one), as sense() checks thousands of fits and reports few.
    """

    ok: np.ndarray
    failed: np.ndarray
    amount: np.ndarray
    describe: dict = field(default_factory=dict, repr=False)   # name -> describe(amount)

    def __len__(self):
        return len(self.ok)

    def reason(self, i: int) -> str:
        name = self.failed[i]
        return self.describe[name](float(self.amount[i])) if name else ""

    @property
    def reasons(self) -> list:
        return [self.reason(i) for i in range(len(self.ok))]


class BoundLine(NamedTuple):
    """A bound wall's pose space: positions p(s) = origin + s * direction in base_link
    (the target's height, on the wall's front plane), every pose with the wall's yaw."""

    origin: np.ndarray
    direction: np.ndarray
    yaw: float


@runtime_checkable
class Validator(Protocol):
    """The post-validator sense() calls (thesis 4.3.7, DESIGN.md 5).

    Attributes
    ----------
    nominal_height : float or None
        Where the pose step and refinement hold z (None: z is free).
    height_tol : float or None
        The height band's half-width (fits far off it are dropped early).
    """

    nominal_height: float | None
    height_tol: float | None

    def check(self, poses, camera_in_base=None, *, relax: float = 1.0) -> CheckResult:
        """Per pose: ok, or which constraint failed and by how much."""

    def bound_line(self) -> BoundLine | None:
        """The line the pose space collapsed to when a wall is bound, else None."""


class NoValidator:
    """Accept every pose (post-validation switched off)."""

    nominal_height = None
    height_tol = None

    def check(self, poses, camera_in_base=None, *, relax=1.0) -> CheckResult:
        n = len(poses)
        return CheckResult(np.ones(n, bool), np.full(n, "", object), np.zeros(n))

    def bound_line(self) -> None:
        return None
